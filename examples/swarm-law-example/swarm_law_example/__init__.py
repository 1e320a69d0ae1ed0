"""A swarm-hils control law packaged on its own: :mod:`swarm_law_example.standoff`."""
