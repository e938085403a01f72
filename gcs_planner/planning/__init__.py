"""The planning core: scenario, terrain, cost, optimisers, smoothing. Pure numpy, no I/O.

Modules: `scenario` (pydantic models, JSON Schema), `errors` (ScenarioError), `terrain` (grid and
bilinear heights), `problem` (validated arrays, limits), `cost` (the swarm-vectorised cost and
the particle layout), `envelope` (conservative terrain blocks for sparse samples), `strategies`
and `swarm` (one PSO engine, four variants), `threat_cost` (F2 and collision depth), `seeds` (seed
sources), `smoothing`, `exact` (closed-form extremes along segments), `feasibility` (exact
verification), `repair` (small AGL misses), `result` and `planner` (plan()), `defaults` (the
defaults and limits, the demo scenario).

Readings of the paper (with ../shared/docs/ipso-notes.md), all defaults, the paper-literal forms
selectable where the notes say:
- Cost: F1 3-D length; F2 danger cost (R+D+S) - d between the collision and danger radii, a
  finite-top threat clear for segments above top + D; F3 standard deviation of the free nodes'
  altitudes; F4 atan2 turning angles plus climb-angle changes. Collision depth and AGL-band
  violation are penalised (finite offset + per-metre slope), never inf.
- IPSO: eq. 13 inertia; learning factors c1 1.2 -> 1.5 and c2 1.5 -> 1.2 exponentially
  (`learning_form="literal"` for eq. 14-15 as printed); Cauchy mutation scaled by each
  coordinate's range and decaying as exp(-beta k/T), greedy (`mutation_form="literal"` for
  eq. 19 as printed). Velocities clamped to 20 % of each range, positions clipped.
- Beyond the paper: nodes are flown in their order along the start-goal line unless the
  coarse route doubles back (`node_order="auto"`); the product's ipso seeds 10 % of its swarm
  from a coarse search (`seeding`) and moves a dense path that misses the AGL band by at most
  10 % of the band back inside it (`altitude_repair`), both off with `paper_faithful=True`; a
  spline that fails verification falls back to a shape-preserving spline, then to the
  optimised polyline. Nothing is reported feasible without passing the exact check.
"""
