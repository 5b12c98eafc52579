"""Which torch calls of a code path would make the host wait for the GPU, found on any device.

On CUDA, ``torch.cuda.set_sync_debug_mode("error")`` is the real check (scripts/bench.py uses
it). It does not exist on the CPU, where nothing waits, so tests there record the calls
instead: ``HostSyncRecorder`` is a ``TorchFunctionMode`` that sees every torch function and
tensor method called inside it and notes those that synchronise on CUDA:

- reading a value on the host: ``.item()``, ``.tolist()``, ``.cpu()``, ``.numpy()``,
  ``bool()/int()/float()`` of a tensor (``if t.any():`` included), printing one;
- results whose shape depends on the data: ``nonzero``, ``unique``, ``bincount``,
  ``masked_select``, one-argument ``torch.where``, indexing with a boolean mask;
- tensors made from host data (``torch.tensor([...])``, ``as_tensor``, ``from_numpy``): a
  host-to-device copy on CUDA.

What it cannot see: ``.to(device)`` (a no-op on the CPU, indistinguishable from a copy to the
host), and anything outside torch (warp's own launches). Each event names the call and the
first caller outside torch and this module.
"""

from __future__ import annotations

import os
import traceback
from typing import NamedTuple

import torch
from torch.overrides import TorchFunctionMode

#: torch's own package directory: frames inside it are not "the caller" (matched as a path
#: prefix, not as a "/torch/" substring, which a checkout in a folder named torch would match)
_TORCH_DIR = os.path.dirname(os.path.realpath(torch.__file__)) + os.sep

HOST_READS = frozenset({"item", "tolist", "cpu", "numpy", "__bool__", "__int__", "__float__", "__index__",
                        "__complex__", "__repr__", "__str__", "__format__"})
DATA_DEPENDENT_SHAPES = frozenset({"nonzero", "argwhere", "unique", "unique_consecutive", "bincount",
                                   "masked_select", "masked_scatter"})
FROM_HOST = frozenset({"tensor", "as_tensor", "from_numpy", "asarray"})


def _is_bool_index(idx) -> bool:
    if isinstance(idx, torch.Tensor):
        return idx.dtype == torch.bool
    if isinstance(idx, (tuple, list)):
        return any(_is_bool_index(i) for i in idx)
    return False


def sync_reason(func, args: tuple, kwargs: dict) -> str | None:
    """Why calling ``func(*args, **kwargs)`` would synchronise with the host on CUDA (or None)."""
    name = getattr(func, "__name__", "")
    if name in HOST_READS:
        return f"{name}() reads a value on the host"
    if name in DATA_DEPENDENT_SHAPES:
        return f"{name}: the output shape depends on the data"
    if name == "where" and len(args) + len(kwargs) == 1:
        return "where(cond): the output shape depends on the data"
    if name in ("__getitem__", "__setitem__", "index_put_", "index_put") and len(args) > 1 and _is_bool_index(args[1]):
        return f"{name} with a boolean mask: the output shape depends on the data"
    if name in FROM_HOST and args and not isinstance(args[0], torch.Tensor):
        return f"torch.{name} of host data: a host-to-device copy"
    return None


class SyncEvent(NamedTuple):
    """One call that would synchronise: why, ``"file:line (function)"`` of the first caller
    outside torch and this module, and that caller's file (real path) on its own."""

    reason: str
    caller: str
    filename: str


def is_under(filename: str, directory: str) -> bool:
    """Whether ``filename`` lies inside ``directory`` (real paths, a whole-directory prefix:
    ``/x/dhim`` does not contain ``/x/dhim-old/a.py``, nor ``/x/dhim/.venv/.../rsl_rl/a.py`` when
    ``directory`` is a package whose site-packages sit inside the checkout: see ``in_package``)."""
    d = os.path.realpath(directory).rstrip(os.sep) + os.sep
    return os.path.realpath(filename).startswith(d)


def in_package(filename: str, module) -> bool:
    """Whether ``filename`` is a source file of the package ``module`` (e.g. ``dhim``): inside
    its directory and not inside a site-packages/dist-packages folder below it (a venv made in
    the checkout holds other packages' files under the same prefix)."""
    root = os.path.dirname(os.path.realpath(module.__file__))
    if not is_under(filename, root):
        return False
    rest = os.path.realpath(filename)[len(root):].split(os.sep)
    return not any(part in ("site-packages", "dist-packages") for part in rest)


def _caller() -> tuple[str, str]:
    here = os.path.realpath(__file__)
    for fr in reversed(traceback.extract_stack()[:-2]):
        f = os.path.realpath(fr.filename)
        if f != here and not f.startswith(_TORCH_DIR):
            return f"{fr.filename}:{fr.lineno} ({fr.name})", f
    return "?", ""


class HostSyncRecorder(TorchFunctionMode):
    """``with HostSyncRecorder() as rec: ...`` then ``rec.events``: ``SyncEvent`` (reason,
    caller, filename) tuples; ``rec.events_in(dhim)`` keeps those whose caller is dhim's own code."""

    def __init__(self) -> None:
        super().__init__()
        self.events: list[SyncEvent] = []

    def events_in(self, module) -> list[SyncEvent]:
        """The events whose caller is a source file of the package ``module`` (``in_package``)."""
        return [e for e in self.events if e.filename and in_package(e.filename, module)]

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        why = sync_reason(func, args, kwargs)
        if why is not None:
            self.events.append(SyncEvent(why, *_caller()))
        return func(*args, **kwargs)
