"""What a jump is, and its landing: one rule for the env (torch, all worlds at once) and the
C-MuJoCo runtime (numpy, one world; dhim/deploy/mujoco_runtime.py).

- A **flight** is a run of policy steps with no foot on the ground.
- It is a **jump** when it lasts at least ``min_air_steps`` steps, the CoM rises above h_thr (the
  reward's near-ground threshold) during it, and it is not the drop after an air spawn (an
  episode that starts in the air: its first flight is the spawn's, until a foot touches down).
- A jump ends at its **touchdown**, the first step with a foot on the ground: there it is
  counted, its apex (the highest CoM height of the flight) is scored (R_peak, the peak-height
  error), and it is a **landing**, judged by roll and pitch.

So rearing on the hind legs or a CoM raised by a bump (a foot stays down: no flight), a short
hop that stays below h_thr (no jump) and the spawn drop (not the policy's) count for nothing:
no jump, no landing, no R_peak, no R_apex (``policy_airborne``), no curriculum credit.

The functions take the array module ``xp`` (``torch`` or ``numpy``) so that both engines run the
same lines; every argument is an array (a 0-d one for a single world).
"""

from __future__ import annotations

from typing import Any, NamedTuple


class JumpState(NamedTuple):
    """Per-world flight bookkeeping after a step."""

    air_steps: Any  #: consecutive policy steps with no foot on the ground, up to this one (int)
    apex: Any  #: highest CoM height of the current flight (of the last one, after its touchdown) [m]
    high: Any  #: the current (or last) flight rose above h_thr (bool)
    spawn: Any  #: the current flight is the drop after an air spawn (bool; cleared by the first contact)


def jump_step(s: JumpState, h, contact, h_thr: float, min_air_steps: int, xp) -> tuple[JumpState, Any]:
    """One policy step: ``h`` the CoM height above the terrain, ``contact`` whether any foot
    touches the ground after the step. Returns (the new state, ``touchdown``): True at the step
    a jump lands (counted, scored at ``state.apex``, judged as a landing)."""
    airborne = ~contact
    starting = airborne & (s.air_steps == 0)
    apex = xp.where(starting, h, xp.where(airborne, xp.maximum(s.apex, h), s.apex))
    above = h > h_thr
    high = xp.where(starting, above, s.high | (airborne & above))
    touchdown = contact & (s.air_steps >= min_air_steps) & s.high & ~s.spawn
    air_steps = xp.where(contact, s.air_steps * 0, s.air_steps + 1)
    return JumpState(air_steps, apex, high, s.spawn & airborne), touchdown


def policy_airborne(s: JumpState):
    """No foot on the ground now, and not the spawn's drop: the steps R_apex may pay."""
    return (s.air_steps > 0) & ~s.spawn


#: the failed landings by their cause: the env's per-episode counter (and last_episode's key) -> the column it
#: becomes in a summary, the share of the landings [%] beyond the roll/pitch tolerance that way (a landing
#: nose up and rolled counts in both; a good landing in none). Pitch > 0 is nose down (ZYX Euler)
LANDING_FAILS = {"landings_nose_up": "Landed nose up (%)", "landings_nose_down": "Landed nose down (%)",
                 "landings_rolled": "Landed rolled (%)"}


def landing_fails(roll, pitch, tol: float) -> dict:
    """LANDING_FAILS' rule at a touchdown: counter name -> whether this roll and pitch fail that way (floats, numpy
    or torch alike: the env and the C-MuJoCo runtime count with it)."""
    return {"landings_nose_up": pitch < -tol, "landings_nose_down": pitch > tol, "landings_rolled": abs(roll) > tol}


def landing_fail_summary(jumps: float, counts: dict) -> dict[str, float]:
    """LANDING_FAILS' columns from the totals of some episodes (``counts``: counter name -> total); NaN
    when there was no jump."""
    jumps = float(jumps)
    return {col: 100.0 * float(counts[k]) / jumps if jumps > 0 else float("nan") for k, col in LANDING_FAILS.items()}


def landing_summary(jumps: float, landing_successes: float, apex_err_sum: float) -> dict[str, float]:
    """Table I's two jump columns from the totals of some episodes: ``Landing SR (%)`` (good
    landings per landing; a landing is a jump's touchdown, so per jump) and ``Height Err. (m)``
    (the mean apex error per jump); NaN for both when there was no jump. Plain floats in, out: the
    env's metrics, the C-MuJoCo runtime's summary and the replay's all report them so."""
    jumps, good, err = float(jumps), float(landing_successes), float(apex_err_sum)
    if jumps <= 0:
        return {"Landing SR (%)": float("nan"), "Height Err. (m)": float("nan")}
    return {"Landing SR (%)": 100.0 * good / jumps, "Height Err. (m)": err / jumps}
