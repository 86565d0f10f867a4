"""Neighbour chains: the runs of a sweep solved in order, each from the last one verified.

A worker process solves a chain's runs one after another with :func:`solve_in_chain`,
holding the last verified run of its chain in a :class:`ChainMemory` of its own (a fresh
worker, after a crash, starts its chain's next run from the scenario's own warm start).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cartpend_ocp.nlp.transcription import Structure
from cartpend_ocp.scenario.schema import Scenario
from cartpend_ocp.solve.api import solve_scenario
from cartpend_ocp.solve.result import Iterate, Solution


@dataclass
class ChainMemory:
    """The last run of a chain solved and verified on its structure's own mesh.

    Attributes
    ----------
    chain : the chain's id (its first run's name), or None before any run.
    structure : the NLP structure the iterate belongs to.
    iterate : its primal-dual point.
    run : its name.
    """

    chain: str | None = None
    structure: Structure | None = None
    iterate: Iterate | None = None
    run: str | None = None

    def offer(self, chain: str, structure: Structure) -> ChainMemory | None:
        """The memory if it holds a point of ``chain`` on ``structure``, else None.

        A new chain forgets the old one's point.
        """
        if chain != self.chain:
            self.chain, self.structure, self.iterate, self.run = chain, None, None, None
        usable = self.iterate is not None and self.structure == structure
        return self if usable else None

    def keep(self, structure: Structure, solution: Solution, run: str) -> None:
        """Remember ``solution`` of run ``run`` if it is verified on the structure's own mesh.

        A refined mesh is a structure of its own: its point is not kept.
        """
        own_mesh = len(solution.fractions) == structure.intervals and np.allclose(
            solution.fractions, structure.mesh_fractions, rtol=0, atol=1e-15
        )
        if solution.solved and solution.iterate is not None and own_mesh:
            self.structure, self.iterate, self.run = structure, solution.iterate, run


def solve_in_chain(
    scenario: Scenario,
    chain: str,
    memory: ChainMemory,
    notes: dict[str, Any] | None = None,
) -> Solution:
    """Solve a run of neighbour chain ``chain``.

    From the primal-dual point ``memory`` holds for the chain, if any (the run's
    ``warm_start`` is then ``neighbour``), else, or when that start is not verified, by the
    normal continuation. ``notes["chain"]["neighbour"]``, if there, is set to the name of the
    run whose point was offered (None without one): the run block of ``summary.json``.
    """
    structure = Structure.of(scenario)
    held = memory.offer(chain, structure)
    if notes is not None and isinstance(notes.get("chain"), dict):
        notes["chain"]["neighbour"] = held.run if held else None
    solution = solve_scenario(scenario, neighbour=held.iterate if held else None)
    memory.keep(structure, solution, scenario.name)
    return solution
