"""Control laws as plug-ins: the interface (:mod:`obc.laws.base`), the built-in laws and the
registry that finds a law by name (:mod:`obc.laws.registry`)."""
