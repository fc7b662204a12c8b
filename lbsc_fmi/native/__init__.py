"""The C sources shared by the compiled core's extension modules and the native controller FMU (no Python in them)."""
