"""dhim's commands: one ``main(argv=None)`` per command, the targets of ``[project.scripts]`` in
pyproject.toml (``dhim-<name>`` is ``dhim.cli.<name>:main``, dashes as underscores: ``dhim-train``,
``dhim-play``, ``dhim-evaluate``, ``dhim-matrix-eval``, ``dhim-export``, ``dhim-sim2sim``,
``dhim-bench``, ``dhim-render-terrain``, ``dhim-reward-check``, ``dhim-plot-training``,
``dhim-compare-physics``, and the diagnostics ``dhim-blowup-probe`` and
``dhim-contact-budget``). ``python scripts/<name>.py`` is a thin wrapper around the same ``main``.

Options that override config keys outside Hydra (``dhim-bench --sim``, ``dhim-compare-physics
--a/--b``, ``dhim-matrix-eval --set``) all take ``key=value`` items, read by
dhim.utils.config.parse_overrides (OmegaConf's dotlist); presets (``--terrain``, ``--preset``,
``--sim2real``) are loaded by dhim.config.load_preset.
"""


def check_checkpoints(parser, checkpoints: list[str], labels: list[str] | None) -> None:
    """The checks every command that takes ``--checkpoint PATH [PATH ...]`` (and ``--labels``)
    makes before it loads anything: one label per checkpoint, every path there; a usage error
    naming the offending one otherwise."""
    from pathlib import Path

    if labels and len(labels) != len(checkpoints):
        parser.error("--labels needs one label per checkpoint")
    for c in checkpoints:
        if not Path(c).exists():
            parser.error(f"checkpoint not found: {c}")


def warn_if_unfixed_hfield(has_heightfield: bool) -> None:
    """Say on stderr, in one line, when mujoco-warp's heightfield fix is not in place and a
    heightfield is simulated (dhim.sim.mjw_fixes.unfixed_warning): evaluate and play go on."""
    import sys

    from dhim.sim import mjw_fixes

    line = mjw_fixes.unfixed_warning(has_heightfield)
    if line is not None:
        print(line, file=sys.stderr, flush=True)
