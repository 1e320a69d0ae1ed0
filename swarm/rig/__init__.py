"""Flying the rig: starting, wiring and supervising its processes here or on a Dask cluster, hosts
as network namespaces, the golden run.
"""
