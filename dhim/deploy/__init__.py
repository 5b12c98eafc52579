"""Deployment: the exported policy and what a runtime needs to feed it (``spec``), and that
policy run in the C MuJoCo engine from the JSON alone (``mujoco_runtime``, sim-to-sim).

Nothing here reads the warp env's observation code: the runtime rebuilds o_t and the
histories from ``MjData`` and ``policy.json``, so a layout, order or scale mismatch between
what the policy was trained on and what the file describes shows up as a failing test
(tests/test_sim2sim.py), not as a robot that falls over on the first step.
"""
