"""A law module that cannot even be imported: its parameter name is longer than MAVLink's 16
characters, which obc.params.ParamSpec refuses (tests/test_lawcheck.py)."""

from obc.params import ParamSpec

TOO_LONG = ParamSpec("PUR_A_NAME_TOO_LONG", 1.0, "", 0.0, 2.0, "17 characters and more")
