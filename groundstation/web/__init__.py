"""The ground station's web face: a page pushed live over a WebSocket by the process that
speaks MAVLink to the swarm (:mod:`groundstation.web.live`), or a finished run played back
from its files (:mod:`groundstation.web.recording`). Every asset is in ``static/``."""
