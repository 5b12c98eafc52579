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
