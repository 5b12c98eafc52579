"""ONNX export of the whole deterministic policy in one self-contained file.

For a :class:`~dhim.algo.actor.DHActorModel`: inputs ``obs`` (B, 45), ``short_hist`` (B, 270),
``long_hist`` (B, 675); outputs ``actions`` (B, 12, the distribution mean) and ``estimates``
(B, 4: v̂_x, v̂_y, v̂_z, ĥ). Normalizer statistics, estimator and MLP are constants of the graph.
For a plain ``MLPModel`` (variant ``none``): input ``obs``, output ``actions``.
The batch dimension is dynamic.
"""

from __future__ import annotations

import contextlib
import inspect
import logging
import os
import warnings

import torch
import torch.nn as nn

OPSET_VERSION = 18


@contextlib.contextmanager
def _dropping(logger: logging.Logger, text: str):
    """Drop ``logger``'s records that contain ``text`` for the duration (torch's exporter warns,
    once per torchvision op, that torchvision is not installed: we export no torchvision op)."""
    def keep(record: logging.LogRecord) -> bool:
        return text not in record.getMessage()

    logger.addFilter(keep)
    try:
        yield
    finally:
        logger.removeFilter(keep)


def export_onnx(actor: nn.Module, path: str | os.PathLike, verbose: bool = False) -> str:
    """Write ``actor``'s deterministic policy to ``path`` (weights embedded). Returns the path.

    Raises RuntimeError if the exporter left weights in a side file.
    """
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    # rsl-rl 5.5.1's MLPModel.as_onnx takes `verbose`, 5.5.2's takes nothing
    takes_verbose = "verbose" in inspect.signature(actor.as_onnx).parameters
    module = actor.as_onnx(verbose=verbose) if takes_verbose else actor.as_onnx()
    module = module.to("cpu").eval()
    # Batch 2: torch.export specializes a dimension of size 1, which would freeze the batch.
    dummy = tuple(x.expand(2, *x.shape[1:]).contiguous() for x in module.get_dummy_inputs())
    batch = torch.export.Dim("batch")
    dynamic_shapes = tuple({0: batch} for _ in dummy)
    side_file = path + ".data"
    if os.path.exists(side_file):
        os.remove(side_file)
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    with warnings.catch_warnings(), _dropping(registration, "torchvision is not installed"):
        warnings.simplefilter("ignore")
        with torch.no_grad():
            torch.onnx.export(
                module,
                dummy,
                path,
                input_names=module.input_names,
                output_names=module.output_names,
                opset_version=OPSET_VERSION,
                dynamo=True,
                external_data=False,
                dynamic_shapes=dynamic_shapes,
                verbose=verbose,
            )
    if os.path.exists(side_file):
        raise RuntimeError(f"ONNX export wrote weights to a side file {side_file}; expected one file")
    return path
