"""The layers hold: planners below the simulator, the simulator below the agents, the command line on top."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# What each package may import of the project's own packages (and of the simulator).
MAY_IMPORT = {"planners": {"planners"}, "regrasp_gym": {"planners", "regrasp_gym", "pybullet"},
              "agents": {"planners", "regrasp_gym", "agents", "pybullet"}, "train": {"agents", "planners", "regrasp_gym"}}
WATCHED = {"planners", "regrasp_gym", "agents", "pybullet", "train"}


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out & WATCHED


def test_each_package_imports_only_the_layers_below_it():
    found = []
    for package, allowed in MAY_IMPORT.items():
        for path in (ROOT / package).rglob("*.py"):
            bad = _imports(path) - allowed
            if bad:
                found.append(f"{path.relative_to(ROOT)} imports {sorted(bad)}")
    assert not found, "\n".join(found)


def test_no_module_reads_another_objects_private_attributes():
    # x._name for any x but self and cls (self.other._name included).
    found = []
    for package in ("planners", "regrasp_gym", "agents", "train"):
        for path in (ROOT / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text())):
                if (isinstance(node, ast.Attribute) and node.attr.startswith("_") and not node.attr.startswith("__")
                        and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))
                        and ast.unparse(node) != "os._exit"):  # the standard library's public name
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {ast.unparse(node)}")
    assert not found, "\n".join(found)
