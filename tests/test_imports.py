"""leglab's modules import downward: no new cycle between its parts, and the parts that were
freed of one stay free.

A part is a top-level module or package of leglab (``engine``, ``stability``, ``sweep``,
``animation``, ...).  Imports inside functions count: they are dependencies too.
"""

import ast
from pathlib import Path

import leglab

PACKAGE = Path(leglab.__file__).resolve().parent

#: no cycle is left: the hopper's design search, which ran its rounds through sweep.hopper_maps
#: from control.studies, lives in leglab.design, above both
KNOWN = set()


def _part(module: str) -> str:
    bits = module.split(".")
    return bits[1] if len(bits) > 1 else ""


def import_edges():
    """{(part, imported part): {modules}} over every ``from ... import`` of leglab's sources."""
    edges = {}
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        module = ".".join(rel.parts[:-1] if path.name == "__init__.py" else rel.parts)
        package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if not target.startswith("leglab"):
                continue
            targets = [target] if node.module else [f"{target}.{a.name}" for a in node.names]
            for t in targets:
                a, b = _part(module), _part(t)
                if a and b and a != b:
                    edges.setdefault((a, b), set()).add(module)
    return edges


def _reach(adjacent, start):
    seen, todo = set(), [start]
    while todo:
        for nxt in adjacent.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def cycle_edges(edges):
    """The edges that lie on a cycle: a -> b where a is reached from b."""
    adjacent = {}
    for a, b in edges:
        adjacent.setdefault(a, set()).add(b)
    return {(a, b) for (a, b) in edges if a in _reach(adjacent, b)}


def test_no_cycle_between_parts_but_the_known_one():
    edges = import_edges()
    on_cycle = cycle_edges(edges)
    assert on_cycle <= KNOWN, {e: sorted(edges[e]) for e in on_cycle - KNOWN}


def test_animations_and_warnings_need_no_model_class():
    """animate draws whatever gives it samples and a runner; a warning or a parameter name
    lives below the analyses that share it."""
    edges = import_edges()
    assert not {b for (a, b) in edges if a == "animation"} & {"control", "trajectory", "runner"}
    assert ("stability", "sweep") not in edges, edges.get(("stability", "sweep"))
    assert ("control", "sweep") not in edges, edges.get(("control", "sweep"))


def test_the_check_sees_a_cycle():
    """The graph is read from the sources: a cycle made in a copy is found."""
    edges = import_edges()
    assert ("sweep", "stability") in edges and ("stability", "engine") in edges
    assert ("engine", "sweep") not in cycle_edges(edges)
    made = cycle_edges(set(edges) | {("engine", "sweep")})  # (the engine importing a sweep)
    assert ("engine", "sweep") in made and ("sweep", "engine") in made and not made <= KNOWN


#: the model classes, each with the folder or module that is its own
MODEL_HOMES = {"SpringMass": ("runner.py",), "ControlledHopper": ("control/",), "HopperGait": ("control/",)}


def test_no_analysis_asks_for_a_model_class():
    """An analysis dispatches through the model interface and the registry
    (``leglab.model.implementation``), never on a model's class: ``isinstance`` with a model
    class appears only in that model's own module."""
    found = []
    for path in PACKAGE.rglob("*.py"):
        rel = path.relative_to(PACKAGE).as_posix()
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance"
                    and len(node.args) == 2):
                continue
            kinds = node.args[1].elts if isinstance(node.args[1], ast.Tuple) else [node.args[1]]
            for kind in kinds:
                name = getattr(kind, "id", None) or getattr(kind, "attr", None)
                if name in MODEL_HOMES and not rel.startswith(MODEL_HOMES[name]):
                    found.append(f"{rel}:{node.lineno} isinstance(..., {name})")
    assert not found, found
