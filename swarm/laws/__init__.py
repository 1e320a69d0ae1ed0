"""Control laws seen from the command line: the conformance checks (`swarm law check`) and any law
flown at the unicycle level in steady wind.
"""
