"""A batched MuJoCo-Warp simulator: one Model/Data for ``nworld`` worlds, torch views of its
state, one policy step (``decimation`` physics steps of the PD law) per graph launch.

The wrapper is thin on purpose. It owns the warp buffers and graphs, exposes zero-copy torch
views, and does nothing on the step or reset path that waits for the host: resets are masked
tensor writes, contact queries are scatters over the contact pool, and overflow/NaN checks
return device tensors that the caller reads when it logs.
"""

from __future__ import annotations

import contextlib
import warnings

import mujoco
import mujoco_warp as mjw
import numpy as np
import torch
import warp as wp
from mujoco_warp._src.types import vec6  # the geomgroup mask type of mjw.rays

from dhim.sim import hfield_contacts, mjw_fixes
from dhim.sim.config import ROBOT_COLLISION_CLASSES, SimCfg
from dhim.sim.model import FOOT_GEOMS, JOINT_NAMES, TERRAIN_GEOM, TERRAIN_GROUP, HeightField, build_model, resolve_path
from dhim.sim.terrain_query import HeightQuery

#: mujoco-warp's heightfield witness points (4.0.0, 4.1.0): float32 cancellation far from the
#: terrain's centre (metres of fake penetration: the blow-ups; dhim/sim/mjw_fixes.py). Applied
#: before any kernel is built (warp resolves the globals at build time); never raises here: a
#: refusal is a warning and MJW_HFIELD_FIX_STATUS, and training refuses a heightfield without it
#: (mjw_fixes.require). DHIM_MJW_HFIELD_FIX=0 leaves mujoco-warp as it is: for comparisons
#: (dhim-blowup-probe), or an explicit opt-out.
MJW_HFIELD_FIX_STATUS = mjw_fixes.ensure()
MJW_HFIELD_FIX = MJW_HFIELD_FIX_STATUS.applied

#: overflows that mean results were truncated: the world's step is not trustworthy
BUFFER_OVERFLOWS = int(
    mjw.OverflowType.NEFC
    | mjw.OverflowType.NJMAX_NNZ
    | mjw.OverflowType.BROADPHASE
    | mjw.OverflowType.NARROWPHASE
    | mjw.OverflowType.CCD
    | mjw.OverflowType.HFIELD
    | mjw.OverflowType.EPA_HORIZON
)
#: the two buffers whose size is ours to choose: constraint rows per world (njmax) and the
#: contact pool shared by all worlds (naconmax = nconmax x nworld)
ROW_OVERFLOWS = int(mjw.OverflowType.NEFC | mjw.OverflowType.NJMAX_NNZ)
POOL_OVERFLOWS = int(mjw.OverflowType.BROADPHASE | mjw.OverflowType.NARROWPHASE)
#: the solver stopped at its iteration limit: a quality diagnostic, not a truncation
SOLVER_LIMITS = int(mjw.OverflowType.ITERATIONS | mjw.OverflowType.LS_ITERATIONS)


def resolve_device(device: str | None) -> str:
    """'auto'/None -> 'cuda:0' when a CUDA device is usable by both torch and warp, else 'cpu'."""
    if device in (None, "auto"):
        return "cuda:0" if torch.cuda.is_available() and wp.get_cuda_device_count() > 0 else "cpu"
    if device == "cuda":
        device = "cuda:0"
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"device {device!r} was asked for, but torch sees no CUDA device")
    if device != "cpu" and not device.startswith("cuda:"):
        raise ValueError(f"unknown device {device!r} (use auto, cpu, cuda or cuda:N)")
    return device


class Simulator:
    """``nworld`` A1 robots on one terrain, stepped together.

    Torch views (shape (nworld, ...), zero-copy, always current): ``qpos``, ``qvel``, ``ctrl``,
    ``xfrc_applied`` (world-frame force, torque at each body's CoM), ``xpos``, ``xquat``,
    ``subtree_com``, ``geom_xpos``, ``gravity`` (per-world gravity vector), ``geom_friction``
    (per world when ``cfg.randomize_friction``).

    For diagnostics (the ``dhim-blowup-probe`` and ``dhim-contact-budget`` commands):
    ``observe_substeps`` calls a function after every physics substep, ``active_contacts`` lists
    the contact pool, ``default_buffer_sizes`` is the buffer sizing rule without the config's
    overrides. They read the device or step without the graph: not for the training path.
    """

    def __init__(self, cfg: SimCfg, nworld: int, terrain: HeightField | None = None, device: str | None = None,
                 spec_hook=None):
        cfg.validate("sim")
        self.cfg = cfg
        self.nworld = int(nworld)
        self.device = resolve_device(device)
        self.terrain = terrain
        wp.config.quiet = True
        wp.config.log_level = max(wp.config.log_level, wp.LOG_WARNING)  # no per-module load lines
        wp.init()
        self.wp_device = wp.get_device(self.device)
        self._wp_stream = self._torch_stream = None
        if self.wp_device.is_cuda:
            # All warp work of this simulator runs on one stream, chosen here (warp's current
            # stream of the device: the same one for every simulator on it); see _warp_scope.
            # Torch's current stream is not changed: a second simulator, or tensors made
            # before this one, are not affected.
            self._wp_stream = self.wp_device.stream
            self._torch_stream = wp.stream_to_torch(self._wp_stream)
            self._ev_in, self._ev_out = torch.cuda.Event(), torch.cuda.Event()
        self.mjm = build_model(cfg, terrain, spec_hook)
        self.decimation = cfg.decimation
        self.dt = cfg.timestep_s * cfg.decimation  #: policy step [s]
        self._ids()
        nconmax, njmax = self._buffer_sizes()
        self.nconmax, self.njmax = nconmax, njmax

        with self._warp_scope():
            batch = {"geom_friction": self.nworld} if cfg.randomize_friction else None
            self.m = mjw.put_model(self.mjm, batch_sizes=batch)
            self.m.opt.warn_overflow = 0  # we report overflows ourselves, per world, without printf spam
            #: the feet's heightfield contacts measured against the surface, not the prisms' sides
            self.hfield_surface_contacts = bool(cfg.hfield_surface_contacts) and hfield_contacts.enable(self.m)
            self.d = mjw.make_data(self.mjm, nworld=self.nworld, nconmax=nconmax, njmax=njmax)
            g = np.tile(np.asarray(self.mjm.opt.gravity, dtype=np.float32), (self.nworld, 1))
            self.m.opt.gravity = wp.array(g, dtype=wp.vec3)  # per-world, allocated before any capture
        self._views()
        self.heights = HeightQuery(terrain, self.device)
        self._step_graph = None
        self._kin_graph = None
        self._substep_observer = None
        self.reset_all()

    # ------------------------------------------------------------------ setup
    @contextlib.contextmanager
    def _warp_scope(self):
        """Where every warp launch and allocation of this simulator happens.

        CUDA: on the simulator's stream, made to wait for the torch work already queued on the
        caller's current torch stream (which may have written the inputs: ctrl, reset states,
        forces), and that torch stream made to wait for it on the way out (later torch ops
        read the results through the zero-copy views). Two event waits, no host sync; warp's
        and torch's current streams are as before afterwards. Graph capture begins and ends
        inside the scope, so the waits are not captured. CPU: warp work is synchronous, only
        the device is scoped."""
        if self._wp_stream is None:
            with wp.ScopedDevice(self.wp_device):
                yield
            return
        caller = torch.cuda.current_stream(self.device)
        same = caller.cuda_stream == self._torch_stream.cuda_stream
        if not same:
            self._ev_in.record(caller)
            self._torch_stream.wait_event(self._ev_in)
        try:
            with wp.ScopedStream(self._wp_stream, sync_enter=False):
                yield
        finally:
            if not same:
                self._ev_out.record(self._torch_stream)
                caller.wait_event(self._ev_out)

    def _ids(self) -> None:
        m = self.mjm
        name = lambda t, i: mujoco.mj_id2name(m, t, i)  # noqa: E731
        self.trunk_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.terrain_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, TERRAIN_GEOM)
        self.foot_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) for n in FOOT_GEOMS]
        self.joint_qposadr = [int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in JOINT_NAMES]
        self.joint_dofadr = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)]) for j in JOINT_NAMES]
        assert self.joint_qposadr == list(range(7, 19)) and self.joint_dofadr == list(range(6, 18))
        # geoms per collision class (body name tells the leg), and which of them collide
        self.geoms_by_class: dict[str, list[int]] = {c: [] for c in ROBOT_COLLISION_CLASSES}
        spec_cls = {}
        spec = mujoco.MjSpec.from_file(str(resolve_path(self.cfg.robot_xml)))
        for g in spec.geoms:
            if g.name and g.classname is not None:
                spec_cls[g.name] = g.classname.name
        for gid in range(m.ngeom):
            gname = name(mujoco.mjtObj.mjOBJ_GEOM, gid)
            cls = spec_cls.get(gname)
            if cls in self.geoms_by_class:
                self.geoms_by_class[cls].append(gid)
        self.colliding_geoms = [g for g in range(m.ngeom) if g != self.terrain_geom and (m.geom_contype[g] or m.geom_conaffinity[g])]
        key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stance")
        if key < 0:
            raise ValueError(f"{self.cfg.robot_xml}: the MJCF needs a keyframe named 'stance'")
        self.stance_qpos = np.array(m.key_qpos[key], dtype=np.float32)
        self.stance_ctrl = np.array(m.key_ctrl[key], dtype=np.float32)

    #: contacts per world the constraint rows are sized for: 1.4 x the worst measured (see below)
    CONTACT_BUDGET = 48

    def _buffer_sizes(self) -> tuple[int, int]:
        """Contact pool and constraint rows: the configured ``nconmax``/``njmax``, else
        ``default_buffer_sizes()``."""
        nconmax, njmax = self.default_buffer_sizes()
        return int(self.cfg.nconmax or nconmax), int(self.cfg.njmax or njmax)

    def default_buffer_sizes(self) -> tuple[int, int]:
        """(nconmax per world, njmax rows per world) that the sizing rule picks for this model
        and contact settings, whatever ``cfg.nconmax``/``cfg.njmax`` say.

        Measured (``dhim-contact-budget``, CPU): worlds on the d = 1 patches of every terrain
        type, spawns spread over the whole patch, gravity DR and disturbances on; scripted pronks
        (two push-off strengths), repeated drops from the apex of a jump to h_cmd, air spawns
        then pronking, and random flailing; 40 worlds x 400 policy steps per scenario and seed,
        counted after every physics substep; 3 seeds default, 2 seeds fast settings. Per world,
        landings on the feet reach 20 contacts / 108 rows with the default elliptic cone and
        condim-6 feet, 22 / 100 with the fast ones (a foot sphere on the heightfield makes up to
        4 contacts, one per prism side, and the calves touch too); the worst are falls
        onto a Perlin bump with trunk, thighs and calves down: 34 contacts / 137 rows (default),
        31 contacts / 141 rows with the pyramidal condim-3 fast settings of the GPU runs (the
        34 / 137 fall: ``--scenario pronk --worlds-per-col 1 --seconds 2``). The old
        budget (16 contacts' rows + joint rows: 140 default, 108 fast) sat inside that tail; at
        4096 worlds 0-2 worlds an iteration went past it and were reset with zero reward.

        njmax: ``CONTACT_BUDGET`` = 48 contacts per world (1.4 x the worst 34, 2.2 x the worst
        landing): up to 16 on the feet (4 feet x 4, mujoco-warp's most per geom pair) at the
        foot's rows per contact, the other 32 at the other geoms' rows, plus a row per joint
        limit side and per friction-loss dof (2 njnt + nv): 236 rows for the default and the
        fast settings alike, 1.7 x the worst measured. (Only a robot lying on its side, which
        the tilt termination ends long before, reaches more: ~66 contacts.) A world past it is
        flagged NEFC, reset and counted, never silently truncated, and training warns once.

        nconmax: mujoco-warp's pool (naconmax = nconmax x nworld) is shared by all worlds and
        must hold the broadphase candidate pairs as well as the contacts. Every colliding robot
        geom overlaps the terrain's bounding box, so a world has exactly as many candidate
        pairs as colliding geoms (26); contacts over all worlds averaged at most 8.9 per world
        at any one step in the measurement (2-5 typical). colliding geoms + 8 per world holds
        both with room.
        """
        ng = len(self.colliding_geoms)
        nconmax = ng + 8
        m = self.mjm

        def rows(condim: int) -> int:
            return 2 * (condim - 1) if self.cfg.cone == "pyramidal" and condim > 1 else condim

        feet = set(self.foot_geoms)
        foot_rows = max(rows(int(m.geom_condim[g])) for g in feet)
        other_rows = max((rows(int(m.geom_condim[g])) for g in self.colliding_geoms if g not in feet), default=foot_rows)
        n_feet = 4 * len(feet)
        contact_rows = n_feet * foot_rows + (self.CONTACT_BUDGET - n_feet) * other_rows
        njmax = contact_rows + 2 * m.njnt + m.nv
        return int(nconmax), int(njmax)

    def _views(self) -> None:
        t = wp.to_torch
        d, m = self.d, self.m
        self.qpos = t(d.qpos)
        self.qvel = t(d.qvel)
        self.ctrl = t(d.ctrl)
        self.actuator_force = t(d.actuator_force)
        self.xfrc_applied = t(d.xfrc_applied)
        self.xpos = t(d.xpos)
        self.xquat = t(d.xquat)
        self.subtree_com = t(d.subtree_com)
        self.geom_xpos = t(d.geom_xpos)
        self.qacc_warmstart = t(d.qacc_warmstart)
        self.overflow = t(d.overflow)
        self.gravity = t(m.opt.gravity)
        self.geom_friction = t(m.geom_friction)
        self._con_geom = t(d.contact.geom)
        self._con_dist = t(d.contact.dist)
        self._con_world = t(d.contact.worldid)
        self._nacon = t(d.nacon)
        self._con_slot = torch.arange(self.d.naconmax, device=self.device)
        self.stance_qpos_t = torch.as_tensor(self.stance_qpos, device=self.device)
        self.stance_ctrl_t = torch.as_tensor(self.stance_ctrl, device=self.device)

    # ------------------------------------------------------------------ stepping
    def _physics(self) -> None:
        for _ in range(self.decimation):
            mjw.step(self.m, self.d)
            if self._substep_observer is not None:
                self._substep_observer(self)
        self._kinematics()

    def _kinematics(self) -> None:
        # after mj_step the position-dependent fields describe the state before the last
        # integration; recompute them so xpos/subtree_com/geom_xpos match qpos
        mjw.kinematics(self.m, self.d)
        mjw.com_pos(self.m, self.d)

    def _launch(self, which: str) -> None:
        fn = self._physics if which == "step" else self._kinematics
        attr = "_step_graph" if which == "step" else "_kin_graph"
        with self._warp_scope():
            if not self.cfg.use_graph or self._substep_observer is not None:
                fn()
                return
            graph = getattr(self, attr)
            if graph is None:
                fn()  # warm-up: compiles/loads every kernel before capture
                with wp.ScopedCapture() as cap:
                    fn()
                graph = cap.graph
                setattr(self, attr, graph)
                return  # the warm-up + capture advanced the state: do not step again
            wp.capture_launch(graph)

    def step(self, ctrl: torch.Tensor | None = None) -> None:
        """One policy step: write joint targets ``ctrl`` (nworld, 12), then ``decimation``
        physics steps with the PD law evaluated at each."""
        if ctrl is not None:
            self.ctrl.copy_(ctrl)
        if self.cfg.use_graph and self._step_graph is None and self._substep_observer is None:
            # first call: capture (warm-up ran the physics once already) -> do it on a copy
            state = self.get_state()
            self._launch("step")
            self.set_state(*state)
            self._launch("step")
            return
        self._launch("step")

    def observe_substeps(self, fn=None) -> None:
        """Call ``fn(sim)`` after every physics substep of ``step`` (the state, contacts and
        constraint counts of that substep are current; kinematics is not yet recomputed). While
        an observer is set, steps run eagerly, outside the CUDA graph: for diagnostics, not
        training. ``fn=None`` removes it."""
        self._substep_observer = fn

    def forward_kinematics(self) -> None:
        """Recompute positions (xpos, subtree_com, geom_xpos) from qpos, e.g. after a reset."""
        if self.cfg.use_graph and self._kin_graph is None:
            self._launch("kin")  # warm-up + capture; kinematics is idempotent
            return
        self._launch("kin")

    # ------------------------------------------------------------------ state
    def get_state(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        return (self.qpos.clone(), self.qvel.clone(), self.qacc_warmstart.clone(), self.ctrl.clone())

    def set_state(self, qpos, qvel, qacc_warmstart=None, ctrl=None) -> None:
        self.qpos.copy_(qpos)
        self.qvel.copy_(qvel)
        if qacc_warmstart is not None:
            self.qacc_warmstart.copy_(qacc_warmstart)
        if ctrl is not None:
            self.ctrl.copy_(ctrl)
        self.forward_kinematics()

    def reset_worlds(self, mask: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor, ctrl: torch.Tensor | None = None) -> None:
        """Masked reset, no host sync: worlds where ``mask`` is True get ``qpos``/``qvel``
        (full (nworld, nq)/(nworld, nv) tensors; only masked rows are used), zero applied
        forces and warm start, cleared overflow flags; then kinematics is recomputed."""
        m = mask.view(-1, 1)
        self.qpos.copy_(torch.where(m, qpos, self.qpos))
        self.qvel.copy_(torch.where(m, qvel, self.qvel))
        self.qacc_warmstart.masked_fill_(m, 0.0)
        self.xfrc_applied.masked_fill_(m.view(-1, 1, 1), 0.0)
        self.overflow.masked_fill_(mask, 0)
        if ctrl is not None:
            self.ctrl.copy_(torch.where(m, ctrl, self.ctrl))
        self.forward_kinematics()

    def reset_all(self) -> None:
        """Every world to the stance keyframe (trunk at the terrain height of the origin)."""
        q = self.stance_qpos_t.expand(self.nworld, -1).clone()
        z0 = self.heights.height_at(q[:, :2])
        q[:, 2] += z0
        mask = torch.ones(self.nworld, dtype=torch.bool, device=self.device)
        self.reset_worlds(mask, q, torch.zeros_like(self.qvel), self.stance_ctrl_t.expand(self.nworld, -1))

    # ------------------------------------------------------------------ queries
    def contact_lookup(self, geom_ids: list[int]) -> tuple[torch.Tensor, int]:
        """A geom-id -> column table for ``in_contact`` (build once, outside the step path)."""
        ids = torch.as_tensor(geom_ids, device=self.device, dtype=torch.long)
        lut = torch.full((self.mjm.ngeom + 1,), -1, dtype=torch.long, device=self.device)
        lut[ids] = torch.arange(ids.numel(), device=self.device)
        return lut, int(ids.numel())

    def in_contact(self, lookup: tuple[torch.Tensor, int]) -> torch.Tensor:
        """(nworld, k) bool: the k geoms of ``lookup`` touch the terrain (signed distance below
        cfg.contact_dist_threshold_m). A scatter over the contact pool: no host sync."""
        lut, k = lookup
        g = self._con_geom.long()
        other = torch.where(g[:, 0] == self.terrain_geom, g[:, 1], g[:, 0])
        col = lut[other.clamp(min=0)]
        ok = (self._con_slot < self._nacon[0]) & (col >= 0) & (self._con_dist < self.cfg.contact_dist_threshold_m)
        flat = torch.where(ok, self._con_world.long() * k + col, torch.full_like(col, self.nworld * k))
        out = torch.zeros(self.nworld * k + 1, dtype=torch.bool, device=self.device)
        out.index_fill_(0, flat, True)
        return out[:-1].view(self.nworld, k)

    def geom_in_contact(self, geom_ids: list[int]) -> torch.Tensor:
        """``in_contact`` for a list of geom ids (builds the table each call: tests, tools)."""
        return self.in_contact(self.contact_lookup(geom_ids))

    def bad_worlds(self, max_speed: float = 50.0) -> tuple[torch.Tensor, torch.Tensor]:
        """(nonfinite_or_exploded, buffer_overflow) per world, as device bool tensors."""
        finite = torch.isfinite(self.qpos).all(-1) & torch.isfinite(self.qvel).all(-1)
        exploded = self.qvel[:, :3].abs().amax(-1) > max_speed
        overflow = (self.overflow & BUFFER_OVERFLOWS) != 0
        return (~finite) | exploded, overflow

    def overflow_report(self) -> dict[str, int]:
        """Host-side summary of the overflow flags (reads the device: call it when logging)."""
        flags = self.overflow.cpu().numpy()
        out = {}
        for f in mjw.OverflowType:
            if f.name in ("NONE", "ALL"):
                continue
            n = int(((flags & int(f)) != 0).sum())
            if n:
                out[f.name] = n
        return out

    def check_overflow(self) -> dict[str, int]:
        """Warn (once per call) when any world hit a buffer limit; returns the report."""
        rep = self.overflow_report()
        trunc = {k: v for k, v in rep.items() if int(getattr(mjw.OverflowType, k)) & BUFFER_OVERFLOWS}
        if trunc:
            warnings.warn(
                f"mujoco-warp buffer overflow in {trunc} worlds (nconmax={self.nconmax} per world, "
                f"naconmax={self.d.naconmax}, njmax={self.njmax}); raise sim.nconmax / sim.njmax",
                RuntimeWarning, stacklevel=2,
            )
        return rep

    def ray_heights(self, xy: torch.Tensor, z_from: float = 50.0) -> torch.Tensor:
        """Terrain height under points ``xy`` (nworld or 1, nray, 2) by vertical ray casts
        against the terrain geom only (mujoco-warp ``rays``). An independent check of
        ``heights.height_at``; allocates, so keep it off the step path."""
        if xy.dim() == 2:
            xy = xy.unsqueeze(0)
        nray = xy.shape[1]
        pnt = torch.cat([xy, torch.full_like(xy[..., :1], z_from)], -1).float().contiguous()
        vec = torch.zeros_like(pnt)
        vec[..., 2] = -1.0
        # outputs are torch tensors (allocated and freed in the caller's stream order), so no
        # warp allocation outlives the scope while torch may still read it
        dist_t = torch.zeros(self.nworld, nray, device=self.device)
        geomid_t = torch.zeros(self.nworld, nray, dtype=torch.int32, device=self.device)
        normal_t = torch.zeros(self.nworld, nray, 3, device=self.device)
        excl_t = torch.full((nray,), -1, dtype=torch.int32, device=self.device)
        group = vec6(*[1.0 if i == TERRAIN_GROUP else 0.0 for i in range(6)])  # terrain group only
        with self._warp_scope():
            mjw.rays(self.m, self.d, wp.from_torch(pnt, dtype=wp.vec3), wp.from_torch(vec, dtype=wp.vec3), group,
                     True, wp.from_torch(excl_t), wp.from_torch(dist_t), wp.from_torch(geomid_t),
                     wp.from_torch(normal_t, dtype=wp.vec3))
        hit = geomid_t == self.terrain_geom
        return torch.where(hit, z_from - dist_t, torch.full_like(dist_t, float("nan")))

    def per_world_counts(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(contacts, constraint rows) of each world as (nworld,) long device tensors, no host
        sync. Rows are what the world asked for: mujoco-warp counts them before it checks
        njmax, so a world past njmax shows its true need (and is flagged NEFC)."""
        valid = self._con_slot < self._nacon[0]
        w = torch.where(valid, self._con_world.long(), torch.full_like(self._con_slot, self.nworld))
        counts = torch.zeros(self.nworld + 1, dtype=torch.long, device=self.device)
        counts.index_add_(0, w, torch.ones_like(w))
        return counts[:-1], wp.to_torch(self.d.nefc).long()

    def active_contacts(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(geom pairs (n, 2) long, signed distances (n,) [m], world ids (n,) long) of the n
        contacts in the pool now. Reads the contact count from the device: for tools, not the
        step path (``in_contact`` and ``per_world_counts`` are the sync-free queries)."""
        n = int(self._nacon[0])
        return self._con_geom[:n].long(), self._con_dist[:n].clone(), self._con_world[:n].long()

    def contact_counts(self) -> tuple[int, int]:
        """(contacts in the pool, max constraint rows of any world): reads the device."""
        with self._warp_scope():  # .numpy() copies on the legacy stream, which waits for ours
            return int(self.d.nacon.numpy()[0]), int(self.d.nefc.numpy().max())
