"""Packaging beyond what pyproject.toml can say: configs/ and assets/ stay at the repository's
root (the layout of a checkout) and are shipped inside the wheel as ``dhim/configs`` and
``dhim/assets`` (package data, found by dhim/paths.py), so a non-editable install works from
any folder as a checkout does. Everything else is in pyproject.toml."""

from setuptools import find_namespace_packages, setup

setup(
    packages=find_namespace_packages(include=["dhim", "dhim.*"]) + ["dhim.configs", "dhim.assets"],
    package_dir={"dhim.configs": "configs", "dhim.assets": "assets"},
    package_data={"dhim.configs": ["**/*.yaml"], "dhim.assets": ["**/*"]},
)
