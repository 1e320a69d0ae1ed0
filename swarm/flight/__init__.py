"""Flights flown in one process, no rig: the unicycle fast path many runs share, `swarm simulate`,
the paper's Table II across vehicle models, and the metrics all of them report.
"""
