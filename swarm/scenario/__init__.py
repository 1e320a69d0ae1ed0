"""The scenario: its file read into typed objects (`model`), the sections and their readers, the
port layout, the placement on hosts, and `wiring`, which turns it into each process's
configuration.
"""
