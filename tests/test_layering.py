"""The import arrows docs/CONVENTIONS.md allows are the ones the code has, and no module cycles.

Every import counts: at module level, inside functions and under ``TYPE_CHECKING``, because an
import moved into a function still ties the two modules together (and hides a cycle).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("wire", "link", "sim", "obc", "groundstation", "swarm")
CONVENTIONS = ROOT / "docs" / "CONVENTIONS.md"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules `name` imports (the longest module that each imported name is in)."""
    def owner(dotted: str) -> str | None:
        while dotted and dotted not in modules:
            dotted = dotted.rpartition(".")[0]
        return dotted or None

    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(m for a in node.names if (m := owner(a.name)))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package[: len(package) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            found.update(m for a in node.names if (m := owner(f"{base}.{a.name}")))
    found.discard(name)
    return found


def import_graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def allowed_arrows(text: str) -> dict[str, set[str]]:
    """The Layering table: room -> the rooms it may import ("every room" expands)."""
    section = text[text.index("## Layering"):]
    section = section[: section.index("\n## ", 3)]
    rows = re.findall(r"^\| `([^`]+)` \| (.+?) \|$", section, flags=re.M)
    rooms = [room.rstrip("/") for room, _ in rows]
    table: dict[str, set[str]] = {}
    for room, cell in rows:
        if cell.startswith("every room"):
            allowed = set(rooms)
            allowed -= {r.rstrip("/") for r in re.findall(r"but `([^`]+)`", cell)}
        else:
            allowed = {r.rstrip("/") for r in re.findall(r"`([^`]+)`", cell)} & set(rooms)
        table[room.rstrip("/")] = allowed - {room.rstrip("/")}
    return table


def room_of(path: str, rooms: set[str]) -> str | None:
    held = [r for r in rooms if path == r or path.startswith(r + "/")]
    return max(held, key=len) if held else None


def _is_empty(path: Path) -> bool:
    body = ast.parse(path.read_text(encoding="utf-8")).body
    return all(isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant) for s in body)


def arrows_against(table: dict[str, set[str]], graph: dict[str, set[str]]) -> list[str]:
    """Each import that runs against the table, and each module no row holds."""
    modules = _modules()
    rooms = set(table)
    where = {m: room_of(str(modules[m].relative_to(ROOT)), rooms) for m in graph}
    bad = [f"{m}: no row of the Layering table holds {modules[m].relative_to(ROOT)}"
           for m, r in where.items() if r is None and not _is_empty(modules[m])]
    for m, deps in sorted(graph.items()):
        for d in sorted(deps):
            a, b = where[m], where[d]
            if a and b and a != b and b not in table[a]:
                bad.append(f"{m} imports {d}: `{a}` may not import `{b}`")
    return bad


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected sets of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    found: list[list[str]] = []
    for start in sorted(graph):
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    x = stack.pop()
                    on_stack.discard(x)
                    comp.append(x)
                    if x == v:
                        break
                if len(comp) > 1:
                    found.append(sorted(comp))
    return found


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_every_import_follows_the_layering_table(graph: dict[str, set[str]]) -> None:
    table = allowed_arrows(CONVENTIONS.read_text(encoding="utf-8"))
    assert {"wire", "link", "sim", "obc", "groundstation", "swarm/scenario",
            "swarm/cli.py"} <= set(table)
    assert table["wire"] == set()
    assert arrows_against(table, graph) == []


def test_no_two_modules_import_each_other_even_through_others(graph: dict[str, set[str]]) -> None:
    assert cycles(graph) == []


def test_the_checks_catch_an_arrow_against_the_table_and_a_cycle() -> None:
    """The two checks fail where they should: on a made-up graph with one of each."""
    table = {"wire": set(), "obc": {"wire"}}
    graph = {"wire.hil": {"obc.core"}, "obc.core": {"wire.hil"}, "wire.geo": set()}
    assert arrows_against(table, graph) == [
        "wire.hil imports obc.core: `wire` may not import `obc`"]
    assert cycles(graph) == [["obc.core", "wire.hil"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_table_reads_every_room_and_its_exceptions() -> None:
    text = ("## Layering\n\n| room | may import |\n| --- | --- |\n"
            "| `wire/` | nothing of the project |\n| `obc/` | `wire/` |\n"
            "| `swarm/commands/` | every room but `swarm/cli.py` |\n"
            "| `swarm/cli.py` | every room |\n\n## Code\n")
    assert allowed_arrows(text) == {
        "wire": set(), "obc": {"wire"}, "swarm/commands": {"wire", "obc"},
        "swarm/cli.py": {"wire", "obc", "swarm/commands"}}
