"""leglab's modules import downward: no new cycle between its parts, and the parts that were
freed of one stay free.

A part is a top-level module or package of leglab (``engine``, ``stability``, ``sweep``,
``animation``, ...).  Imports inside functions count: they are dependencies too.
"""

import ast
from pathlib import Path

import leglab

PACKAGE = Path(leglab.__file__).resolve().parent

#: the one cycle left, control <-> sweep: the hopper's design search (control.studies) runs its
#: rounds through sweep.hopper_maps, whose maps run hoppers.  One design-search module above
#: both (leglab.design) removes it; until then these edges, and no other, may close a cycle.
KNOWN = {("sweep", "control"), ("control", "sweep")}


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
    assert edges.get(("control", "sweep")) == {"leglab.control.studies"}  # (the design search)


def test_the_check_sees_a_cycle():
    """The graph is read from the sources: a cycle made in a copy is found."""
    edges = import_edges()
    assert ("sweep", "stability") in edges and ("stability", "engine") in edges
    assert ("engine", "sweep") not in cycle_edges(edges)
    made = cycle_edges(set(edges) | {("engine", "sweep")})  # (the engine importing a sweep)
    assert ("engine", "sweep") in made and ("sweep", "engine") in made and not made <= KNOWN
