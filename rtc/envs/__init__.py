"""Gymnasium environments of the rtc testbed; importing this package registers them.

>>> import gymnasium, rtc.envs
>>> env = gymnasium.make("rtc/ArmOnVessel-v0")

The registrations are data (:data:`REGISTRATIONS`); registering is idempotent, so
re-importing or reloading this package does not warn about overriding.
"""

from __future__ import annotations

import gymnasium

#: Id of :class:`~rtc.envs.arm_on_vessel.ArmOnVesselEnv`.
ARM_ON_VESSEL_ID = "rtc/ArmOnVessel-v0"
#: Episode length in control steps: 10 s at the default 1 ms control period (frame_skip=1 on
#: the model's 1 ms timestep). Change it with ``gymnasium.make(id, max_episode_steps=...)``.
MAX_EPISODE_STEPS = 10_000

REGISTRATIONS: tuple[dict, ...] = (
    {"id": ARM_ON_VESSEL_ID, "entry_point": "rtc.envs.arm_on_vessel:ArmOnVesselEnv",
     "max_episode_steps": MAX_EPISODE_STEPS},
)


def register_envs() -> None:
    """Register every entry of :data:`REGISTRATIONS` not yet in gymnasium's registry."""
    for spec in REGISTRATIONS:
        if spec["id"] not in gymnasium.registry:
            gymnasium.register(**spec)


register_envs()

from rtc.envs.arm_on_vessel import (  # noqa: E402
    OBS,
    OBSERVATION_LAYOUT,
    ArmOnVesselEnv,
    ControllerPolicy,
    Rollout,
    rollout,
)

__all__ = ["ARM_ON_VESSEL_ID", "MAX_EPISODE_STEPS", "REGISTRATIONS", "register_envs", "ArmOnVesselEnv",
           "ControllerPolicy", "OBS", "OBSERVATION_LAYOUT", "Rollout", "rollout"]
