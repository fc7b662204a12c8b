"""The built-in problems, one package each: ``ccc`` (the paper's connected cruise control) and
``acc`` (Ames et al.'s adaptive cruise control)."""
