"""The scripted pronks' names and the bounds of ScriptedController's label options, without torch.

ScriptedController (dhim.envs.scripted) checks its keywords against them, and the imitation config
(dhim.algo.imitation_config, torch-free: it is the Hydra schema of the ``imitation`` group) checks its
``teacher_*`` keys against the same numbers, so a bound changes in one place."""

#: the scripted behaviours that pronk (the teachers a student may imitate)
PRONKS = ("pronk", "pronk_fwd")
#: the pronks: policy steps on the ground after the push-off's end before the cycle restarts (a
#: push that did not lift off; in the teacher's own pronk a flight starts within 2-3 steps); also the
#: most steps ``push_hold_steps`` may hold the extension
RETRY_STEPS = 10
#: the largest roll_gain: per rad of roll, along crouch - extend
ROLL_GAIN_MAX = 2.0
#: the largest flight_level_gain (1: the legs' full measured compensation of the trunk's tilt, see ScriptedController)
FLIGHT_LEVEL_GAIN_MAX = 2.0
#: h_offset's range [m]: the push-off is sized for an apex of h_cmd + h_offset
H_OFFSET_RANGE_M = (-0.2, 0.3)
#: h_offset_per_mps's range [m per m/s of |v_x^cmd|]: the push-off's apex target rises with the commanded speed
H_OFFSET_PER_MPS_RANGE = (-0.3, 0.5)
#: ramp_from's default: the ramping crouch starts at half its depth
RAMP_FROM = 0.5
#: ramp_from's range: the ramping crouch's first step's share of its full depth (1: no ramp in the crouch)
RAMP_FROM_RANGE = (0.0, 0.95)

#: the numeric label options' bounds: ScriptedController's keyword -> (lowest, highest, what they count,
#: integer only). ScriptedController raises ValueError outside them, the imitation config ConfigError
#: naming its teacher_* key (bound_error: one message for both)
OPTION_BOUNDS: dict[str, tuple[float, float, str, bool]] = {
    "push_hold_steps": (0, RETRY_STEPS, "steps (the teacher's retry)", True),
    "h_offset": (*H_OFFSET_RANGE_M, "m (the push-off's apex target above h_cmd)", False),
    "h_offset_per_mps": (*H_OFFSET_PER_MPS_RANGE, "m per m/s of |v_x^cmd|", False),
    "roll_gain": (0.0, ROLL_GAIN_MAX, "per rad of roll", False),
    "ramp_from": (*RAMP_FROM_RANGE, "of the crouch's depth", False),
    "flight_level_gain": (0.0, FLIGHT_LEVEL_GAIN_MAX, "of the legs' full compensation of the trunk's tilt", False),
}


def bound_error(kw: str, value, name: str | None = None) -> str | None:
    """None where ``value`` of label option ``kw`` is inside OPTION_BOUNDS, else the error's message, which
    calls the value ``name`` (the imitation config's key; ``kw`` by default)."""
    lo, hi, unit, integer = OPTION_BOUNDS[kw]
    if lo <= value <= hi and (not integer or int(value) == value):
        return None
    return f"{name or kw} must be {'an integer ' if integer else ''}in [{lo}, {hi}] {unit}, got {value!r}"
