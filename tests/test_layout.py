"""The package's layout: no import circles, and no module imports a layer above its own (README, Layout)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "impc_bench"

#: bottom to top; a module may import its own layer and the layers below it
LAYERS = ("util", "config", "qp", "sim", "controllers", "study", "results", "commands", "entry")
TOP_LEVEL_ENTRY_POINTS = {"__init__", "__main__", "app", "api", "testing", "callbacks", "aggregate", "regress", "cli"}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports(path: Path, known: set[str]) -> set[str]:
    """Every impc_bench module ``path`` imports, also inside functions (``from a import b``: module a.b
    if it is one, else a)."""
    found = set()
    package = module_name(path) if path.name == "__init__.py" else module_name(path).rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names if alias.name.startswith("impc_bench")}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1] + ([base] if base else []))
            if not base.startswith("impc_bench"):
                continue
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in known else base)
    return {m for m in found if m in known}


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1 or (len(parts) == 2 and parts[1] in TOP_LEVEL_ENTRY_POINTS):
        return LAYERS.index("entry")
    return LAYERS.index(parts[1])


def graph() -> dict[str, set[str]]:
    found = modules()
    return {name: imports(path, set(found)) - {name} for name, path in found.items()}


def test_no_import_cycles():
    edges = graph()
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(edges[node]):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node)


def test_no_module_imports_a_layer_above_its_own():
    upward = [f"{src} imports {dst}" for src, dsts in graph().items() for dst in dsts if layer(dst) > layer(src)]
    assert not upward, "\n".join(upward)


def test_top_level_holds_only_entry_points_and_packages():
    stray = sorted(p.stem for p in PACKAGE.glob("*.py") if p.stem not in TOP_LEVEL_ENTRY_POINTS)
    assert not stray, f"modules beside the packages: {stray}"
    for package in LAYERS[:-1]:
        assert (PACKAGE / package / "__init__.py").is_file(), package


def test_the_cycle_check_finds_a_cycle(tmp_path):
    """The checker itself: a two-module circle through an import inside a function is found."""
    a, b = tmp_path / "impc_bench" / "a.py", tmp_path / "impc_bench" / "b.py"
    a.parent.mkdir()
    a.write_text("def f():\n    from impc_bench.b import g\n")
    b.write_text("from impc_bench import a\n")
    known = {"impc_bench.a", "impc_bench.b"}
    global PACKAGE
    saved, PACKAGE = PACKAGE, tmp_path / "impc_bench"
    try:
        assert imports(a, known) == {"impc_bench.b"} and imports(b, known) == {"impc_bench.a"}
    finally:
        PACKAGE = saved


def test_one_run_reads_the_mjcf_once(monkeypatch):
    """From ``simulate(overrides=...)`` to the plant (scenario derivation from the robot's own limits
    included), the robot's model file is parsed once."""
    from impc_bench import simulate
    from impc_bench.sim import robot

    reads = []
    parse = robot.load_model
    monkeypatch.setattr(robot, "load_model", lambda path: reads.append(path) or parse(path))
    robot._read.cache_clear()
    result = simulate("impc", scenario="2", duration=0.05, overrides={"robot": "planar2", "output.plots": False})
    assert result.summary["robot"] == "planar2" and result.summary["completed"]
    assert len(reads) == 1, reads


def test_robot_is_built_once_and_handed_on():
    """resolve_runs builds one Robot for all runs of a config; the plant simulates a copy of its model."""
    from conftest import make_cfg

    from impc_bench.sim.plant import ArmPlant
    from impc_bench.study.plan import resolve_runs

    runs = resolve_runs(make_cfg("robot=panda7"))
    assert len({id(spec.robot) for spec in runs}) == 1
    robot = runs[0].robot
    assert robot.n_joints == 7 and robot.name == "panda7" and robot.own_limits is not None
    plant = ArmPlant.from_config(make_cfg("robot=panda7", "robot.mass_scale=2"), 0.001, robot=robot)
    assert plant.model is not robot.nominal
    assert plant.model.body_mass[1] == 2 * robot.nominal.body_mass[1]  # the nominal model stays unperturbed
