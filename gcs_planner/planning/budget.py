"""How much memory a plan's budget needs, estimated before anything is allocated (pure).

The planner's memory grows with the swarm, not with the iterations: per particle row it holds
- the swarm engine's state, `SWARM_ARRAYS` arrays of (N, D) values (positions, velocities,
  personal bests, bounds and velocity limits as full arrays, the r1/r2 draws, a work buffer,
  the global best repeated per row);
- one cost call on the (N + m, D) swarm and mutants: `SEGMENT_ARRAYS` (P, S) arrays for the
  path terms, `SAMPLE_ARRAYS` (L, P * S) arrays for the terrain-clearance samples (positions,
  envelope indices, floors and ceilings) and `THREAT_ARRAYS` (K, P * S) arrays for the dense
  threat term,
with D = 3 * nodes, S = nodes + 1 segments, L = samples per segment + 2, K threats. The counts
are upper bounds measured with tracemalloc (tests/gcs_planner/planning/test_budget.py checks
that the estimate stays above the measured peak and within a small factor of it), and
`SAFETY` covers numpy's short-lived temporaries. A refined retry (twice the nodes) is counted
when the options allow one, since it is the larger of the two runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SWARM_ARRAYS = 14
SEGMENT_ARRAYS = 20
SAMPLE_ARRAYS = 11
THREAT_ARRAYS = 3
SAFETY = 1.25
TERRAIN_BYTES_PER_CELL = 16  # the float32 copy and the multi-level envelope of the grid
MAX_SAMPLES_PER_SEGMENT = 6  # `cost.auto_samples_per_segment` never picks more
_ITEM_BYTES = {"float32": 4, "float64": 8}


@dataclass(frozen=True)
class MemoryEstimate:
    """The estimated peak of one plan, and the budget it was computed for."""

    bytes: int
    particles: int
    nodes: int  # the most free nodes the plan may use (after a refined retry)
    threats: int

    @property
    def gib(self) -> float:
        return self.bytes / 2**30


def swarm_memory_bytes(
    particles: int,
    nodes: int,
    threats: int,
    *,
    samples_per_segment: int = MAX_SAMPLES_PER_SEGMENT,
    mutants: int = 0,
    precision: str = "float32",
) -> int:
    """Bytes the swarm and one cost call over it need at their peak (see the module doc)."""
    if particles < 1 or nodes < 1 or threats < 0 or samples_per_segment < 1 or mutants < 0:
        raise ValueError("particles, nodes and samples must be >= 1; threats, mutants >= 0")
    item = _ITEM_BYTES[precision]
    dims, segments, samples = 3 * nodes, nodes + 1, samples_per_segment + 2
    rows = particles + mutants
    swarm = SWARM_ARRAYS * particles * dims
    per_row = segments * (SEGMENT_ARRAYS + SAMPLE_ARRAYS * samples + THREAT_ARRAYS * threats)
    return math.ceil(SAFETY * item * (swarm + rows * per_row))


def plan_memory(
    particles: int,
    nodes: int,
    threats: int,
    terrain_cells: int,
    *,
    refined_nodes: int | None = None,
    samples_per_segment: int = MAX_SAMPLES_PER_SEGMENT,
    mutants: int = 0,
    precision: str = "float32",
) -> MemoryEstimate:
    """The peak of a plan: the larger of its runs (`refined_nodes`: the retry's node count,
    None when there is no retry) plus the terrain's derived grids."""
    largest = max(nodes, refined_nodes or 0)
    swarm = max(
        swarm_memory_bytes(
            particles,
            count,
            threats,
            samples_per_segment=samples_per_segment,
            mutants=mutants,
            precision=precision,
        )
        for count in {nodes, largest}
    )
    total = swarm + TERRAIN_BYTES_PER_CELL * max(terrain_cells, 0)
    return MemoryEstimate(bytes=total, particles=particles, nodes=largest, threats=threats)
