"""`swarm bench`: the suite and its result document, one measured rig run, the sweep and multi-host
figures, and how the results are shown.
"""
