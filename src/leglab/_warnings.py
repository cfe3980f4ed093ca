"""Warnings that analyses on several floors raise (a base module, so that none of them
imports another for its warning)."""

from __future__ import annotations

__all__ = ["InterruptedSweepWarning"]


class InterruptedSweepWarning(UserWarning):
    """A long computation was interrupted (Ctrl-C, a lost worker) or stopped at a cap: what
    was computed is returned, and the rest is marked as not computed."""
