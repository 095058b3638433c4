"""trainer/'s layers import only downwards: motion <- learn <- (evaluation, contract) <- cli.

Every import of every trainer module (at its top or inside a function) is read with ast and
resolved to the trainer module it names; a module may import its own layer, a lower one and the
shared utilities (trainer.errors, trainer.io_utils), which import nothing of the trainer.
evaluation and contract stand side by side and import neither the other.
"""
from __future__ import annotations

import ast
from pathlib import Path

TRAINER = Path(__file__).resolve().parents[2] / "trainer"
SHARED = {"errors", "io_utils"}
RANK = {"shared": 0, "motion": 1, "learn": 2, "evaluation": 3, "contract": 3, "cli": 4, "entry": 5}


def layer(module: str) -> str:
    """The layer of a dotted trainer module name ("trainer.learn.model" -> "learn")."""
    parts = module.split(".")
    if len(parts) == 1:
        return "entry"  # the trainer package itself
    if parts[1] in SHARED:
        return "shared"
    if parts[1] == "__main__":
        return "entry"
    return parts[1]


def module_name(path: Path) -> str:
    rel = path.relative_to(TRAINER.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, dotted trainer module) for every import of the trainer in the file."""
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "trainer"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "trainer":
                continue
            if target == "trainer":  # from trainer import errors: the names are the modules
                out += [(node.lineno, f"trainer.{a.name}") for a in node.names]
            else:
                out.append((node.lineno, target))
    return out


def allowed(importer: str, imported: str) -> bool:
    a, b = layer(importer), layer(imported)
    if b == "shared":
        return a != "shared"
    if a == b:
        return True
    return RANK[b] < RANK[a] and not {a, b} == {"evaluation", "contract"}


def test_every_module_is_in_a_layer():
    for path in sorted(TRAINER.rglob("*.py")):
        assert layer(module_name(path)) in RANK, f"{path}: not in a layer ({', '.join(RANK)})"
        if path.parent == TRAINER:
            assert path.stem in SHARED | {"__init__", "__main__"}, \
                f"{path}: a new top-level module; put it in the layer it belongs to"


def test_no_layer_imports_a_higher_one():
    bad = []
    for path in sorted(TRAINER.rglob("*.py")):
        me = module_name(path)
        for line, target in imported_modules(path):
            if not allowed(me, target):
                bad.append(f"{path.relative_to(TRAINER.parent)}:{line}: {layer(me)} imports {target} ({layer(target)})")
    assert not bad, "imports against the layers:\n" + "\n".join(bad)


def test_the_check_sees_imports_inside_functions_and_relative_ones(tmp_path):
    assert not allowed("trainer.motion.repetition", "trainer.evaluation.scoring")
    assert not allowed("trainer.learn.train", "trainer.cli.main")
    assert not allowed("trainer.evaluation.evaluate", "trainer.contract.vectors")
    assert not allowed("trainer.errors", "trainer.motion.bvh")
    assert allowed("trainer.evaluation.evaluate", "trainer.learn.train")
    assert allowed("trainer.learn.train", "trainer.errors")
    found = dict((t, n) for n, t in imported_modules(TRAINER / "learn" / "clip.py"))
    assert "trainer.motion.bvh" in found  # imported inside load_clip
    found = dict((t, n) for n, t in imported_modules(TRAINER / "learn" / "model_folder.py"))
    assert "trainer.learn.calibrate" in found  # relative, inside write_model_dir
