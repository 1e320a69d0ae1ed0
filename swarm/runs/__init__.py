"""A run directory and what is read from it: the summary and plots, the formation report, modes,
trajectories, closest approaches, telemetry logs, journal replay, a finished run for the web
ground station.
"""
