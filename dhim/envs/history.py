"""The observation histories H_s and H_l: one frame ring, read as strided windows. One rule for the
env (torch, all worlds at once) and the C-MuJoCo runtime (numpy, one world;
dhim/deploy/mujoco_runtime.py).

- The ring holds the last ``size`` frames o_t, the newest at ``ptr``; ``size`` is the longest
  window's span, ``(len - 1) * stride + 1`` (H_l: 14 * 3 + 1 = 43 frames).
- A window ``(len, stride)`` is ``[o_{t-(len-1) stride}, ..., o_{t-stride}, o_t]``, oldest first:
  H_s = (6, 1) = o_{t-5..t}; H_l = (15, 3) = o_{t-42}, o_{t-39}, ..., o_t.
- At an episode's first step every slot holds its first frame (HIMLoco keeps the previous
  episode's frames: we do not), so no window reaches across an episode boundary.

``HistoryRing`` takes the array module ``xp`` (``torch`` or ``numpy``) and a zeroed buffer of shape
``(*batch, size, dim)`` (``()`` batch for one world); the slot tables are built once, so a step
costs one write and one gather per window, and nothing reads the device.
"""

from __future__ import annotations

from typing import Any


def history_windows(obs_cfg) -> dict[str, tuple[int, int]]:
    """The task's windows ``name -> (len, stride)`` from its ObsCfg: H_s every step, H_l every
    ``long_stride``-th (policy.json's ``history`` holds the same, as {"len", "stride"})."""
    return {"short": (int(obs_cfg.short_len), 1), "long": (int(obs_cfg.long_len), int(obs_cfg.long_stride))}


def ring_size(windows: dict[str, tuple[int, int]]) -> int:
    """Frames the ring keeps: the longest span of the ``name -> (len, stride)`` windows."""
    return max((n - 1) * s + 1 for n, s in windows.values())


def window_slots(ptr, length: int, stride: int, size: int, xp):
    """Ring slots of the window ``(length, stride)`` ending at the newest frame's slot ``ptr``
    (an int, or an array of them: one row of slots per entry), oldest first."""
    offsets = stride * xp.arange(length - 1, -1, -1)
    return (ptr - offsets) % size


class HistoryRing:
    """The frame ring of the windows ``name -> (len, stride)`` in ``buf`` (zeros, (*batch, size, dim))."""

    def __init__(self, buf: Any, windows: dict[str, tuple[int, int]], xp):
        self.xp, self.windows = xp, dict(windows)
        self.size = ring_size(self.windows)
        if buf.shape[-2] != self.size:
            raise ValueError(f"the ring buffer holds {buf.shape[-2]} frames, the windows need {self.size}")
        self.buf = buf
        self.ptr = 0
        ptrs = xp.arange(self.size)[:, None]
        #: per window, the slots for each position of the newest frame: (size, len), built once
        self._slots = {name: self._on_device(window_slots(ptrs, n, s, self.size, xp))
                       for name, (n, s) in self.windows.items()}

    def _on_device(self, idx):
        to = getattr(idx, "to", None)  # torch: the buffer's device; numpy: as it is
        return to(self.buf.device) if to is not None else idx

    def push(self, frame, reset=None) -> None:
        """Add the newest frame (*batch, dim). Where ``reset`` (*batch) bool is True, an episode
        starts: every slot of that ring becomes this frame."""
        self.ptr = (self.ptr + 1) % self.size
        self.buf[..., self.ptr, :] = frame
        if reset is not None:
            self.buf = self.xp.where(reset[..., None, None], frame[..., None, :], self.buf)

    def fill(self, frame) -> None:
        """Every slot of every ring becomes ``frame`` (an episode's first step, all worlds)."""
        self.buf[...] = frame[..., None, :]

    @property
    def newest(self):
        """The newest frame o_t (*batch, dim)."""
        return self.buf[..., self.ptr, :]

    def window(self, name: str):
        """Window ``name``, flattened oldest first: (*batch, len * dim)."""
        frames = self.buf[..., self._slots[name][self.ptr], :]
        return frames.reshape(*self.buf.shape[:-2], -1)
