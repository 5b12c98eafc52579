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
