"""What both ends of a wire agree on, written once: the ground floor of the rig.

MAVLink channel maps and fast codec (:mod:`wire.hil`, :mod:`wire.fastmav`), the flight modes
(:mod:`wire.modes`), geodesy (:mod:`wire.geo`), the sim -> radio feed format
(:mod:`wire.feed`) and its wrapping byte counts (:mod:`wire.bytecount`), the control law's radio
payload (:mod:`wire.lawpayload`), configuration-file decoding (:mod:`wire.configfile`) and
``HOST:PORT`` addresses (:mod:`wire.address`). ``sim``, ``obc``, ``link`` and ``groundstation``
import it; it imports none of them.
"""
