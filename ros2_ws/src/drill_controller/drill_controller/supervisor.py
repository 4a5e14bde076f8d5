"""Controller supervision: laws by name, activation at a cycle boundary, reset from the
measurement.

What a rig's drive controller does when the operator switches laws: the incoming law
starts at the boundary from the measurement and the torque acting (bumpless), then
answers every measurement while it is active. The controller node runs one law through
it; ``run_device`` runs all of a scenario's laws through it. The batched closed loop
(:mod:`drill_plant.closed_loop`) does the same in its compiled cycle; test_scenario.py
checks that a device run equals the offline run.
"""
from __future__ import annotations

from typing import Mapping

from .base import Command, ConfigError, ControlLaw, Measurement


class Supervisor:
    """Holds laws by name and runs the active one.

    Parameters
    ----------
    laws : mapping of name -> ControlLaw
    """

    def __init__(self, laws: Mapping[str, ControlLaw]) -> None:
        if not laws:
            raise ConfigError("a supervisor needs at least one law")
        self.laws = dict(laws)
        self.active: str | None = None

    def step(self, active: str | None, measurement: Measurement) -> tuple[Command | None, bool]:
        """One control instant with ``active`` in charge (None: none of ours).

        Returns
        -------
        command : Command or None
            The active law's command (None when no law of ours is active).
        activated : bool
            ``active`` took over at this instant: it was reset from ``measurement``
            (``measurement.applied_torque`` is the torque acting, for a bumpless start).
        """
        if active is not None and active not in self.laws:
            raise ConfigError(f"unknown controller {active!r}; known: {sorted(self.laws)}")
        activated = active != self.active
        self.active = active
        if active is None:
            return None, False
        law = self.laws[active]
        if activated:
            law.reset(measurement)
        return law.update(measurement), activated

    def deactivate(self) -> None:
        """None of our laws is in charge any more (the next activation resets again)."""
        self.active = None

    def retune(self, name: str, new: ControlLaw) -> None:
        """Give law ``name`` the gains of ``new`` from its next update (its state carries over)."""
        self.laws[name].retune(new)
