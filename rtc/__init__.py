"""rtc: a MuJoCo testbed for tracking and regulation control of a 2-DOF arm with unbalance on a ship."""

__version__ = "0.1.0"
