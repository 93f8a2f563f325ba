"""Where the shipped assets (robot, table, objects) live, installed or in a checkout."""

from __future__ import annotations

from pathlib import Path

_HERE = Path(__file__).resolve().parent


def assets_dir() -> Path:
    """The assets folder: planners/assets in an installed wheel, ./assets in a checkout."""
    for candidate in (_HERE / "assets", _HERE.parent / "assets"):
        if (candidate / "robots" / "hironx" / "hironx.urdf").is_file():
            return candidate
    raise FileNotFoundError("regrasp-gym assets not found; reinstall the package (pip install regrasp-gym)")


def asset_path(*parts: str) -> Path:
    """Path of a shipped asset, e.g. asset_path('robots', 'hironx', 'hironx.urdf')."""
    p = assets_dir().joinpath(*parts)
    if not p.exists():
        raise FileNotFoundError(f"no asset {'/'.join(parts)} in {assets_dir()}")
    return p


HIRONX_URDF = ("robots", "hironx", "hironx.urdf")
HIRONX_SRDF = ("robots", "hironx", "hironx.srdf")
TABLE_URDF = ("table", "table.urdf")
GRIPPER_URDF = ("robots", "hironx", "gripper.urdf")
