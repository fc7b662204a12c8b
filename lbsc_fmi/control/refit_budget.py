"""How many hyper-parameter refits one control step may run (GpDesign.refits_per_step).

A refit (a bounded L-BFGS-B on the log marginal likelihood, 0.05-0.5 ms in C) is by far the
longest thing a control step does; when several channels ask for one in the same step (the
window filling at once for all, a scheduled refit followed by a surprise, two channels
surprised together) the step stacks them, and its worst case is the stack, not one refit.
The budget serves at most ``per_step`` refits a step and lets the others wait: a refused
channel is *owed* a refit, and owed channels are served first on the next steps, lowest
channel first (so no channel waits behind another that keeps asking). A channel that waits
predicts with its current hyper-parameters, as between refits.

The rule depends on step counts only, never on time, so replays stay exact; the compiled
core, the reference core and the native controller FMU (lbsc_fmi/native/controller.c) apply
the same one. ``per_step`` 0 serves every request at once.
"""

from __future__ import annotations

__all__ = ["RefitBudget"]


class RefitBudget:
    """The refit tokens of one control step, over ``n_channels`` learned channels."""

    def __init__(self, n_channels: int, per_step: int) -> None:
        self.per_step = per_step
        self._owed = [False] * n_channels
        self._n_owed = 0
        self._reserved: set[int] = set()
        self._free = per_step
        self.n_deferred = 0

    @property
    def any_owed(self) -> bool:
        return self._n_owed > 0

    def start_step(self) -> None:
        """Reserve this step's tokens for the owed channels (lowest first), the rest free.
        (Called every control step: nothing but two assignments when no channel is owed.)"""
        if not self._n_owed:
            self._free = self.per_step
            return
        owed = [j for j, o in enumerate(self._owed) if o][: self.per_step]
        self._reserved = set(owed)
        self._free = self.per_step - len(owed)

    def owed(self, channel: int) -> bool:
        """Whether ``channel`` holds a token reserved this step (it is owed a refit)."""
        return channel in self._reserved

    def grant(self, channel: int) -> bool:
        """``channel`` asks to refit now: True if it may (then it is owed nothing), False if
        it must wait (then it is owed a refit)."""
        if not self.per_step:
            return True
        if channel in self._reserved:
            self._reserved.discard(channel)
        elif self._free > 0:
            self._free -= 1
        else:
            if not self._owed[channel]:
                self._owed[channel] = True
                self._n_owed += 1
                self.n_deferred += 1
            return False
        if self._owed[channel]:
            self._owed[channel] = False
            self._n_owed -= 1
        return True
