"""Observers of the run loop (:class:`~ibm_solver.simulation.Simulation`).

An observer plugs into the one run loop through these calls, in this order:

* ``on_start(sim)``: after the solver is built and, on a restart, the checkpoint read
  (``sim.restarted_from`` is its step, else None); before the first step;
* ``on_step(sim, dt)``: after every step of length dt (``sim.state`` is the new state), before the
  divergence guards;
* ``on_checkpoint(sim)``: just before the flow checkpoint is written (an observer saves what it needs
  to continue after a restart, and flushes its records);
* ``summary(sim, out)``: adds its keys to the summary dict ``out`` (summary.json);
* ``on_finish(sim, status)``: the run ends with ``status`` "completed", "interrupted" or "diverged"
  (close files, write final outputs).

:class:`Observer` implements every call as a no-op, so an observer defines only what it uses.
"""
from __future__ import annotations


class Observer:
    """A run-loop observer whose every call does nothing (see the package docstring)."""

    def on_start(self, sim) -> None:
        return None

    def on_step(self, sim, dt: float) -> None:
        return None

    def on_checkpoint(self, sim) -> None:
        return None

    def summary(self, sim, out: dict) -> None:
        return None

    def on_finish(self, sim, status: str) -> None:
        return None


class StepCallback(Observer):
    """An observer made of one function ``fn(sim)`` called after every step (diagnostics, tests)."""

    def __init__(self, fn):
        self.fn = fn

    def on_step(self, sim, dt: float) -> None:
        self.fn(sim)
