"""The package as users install it: its dependencies, its ROS 2 executables and launch file, its
example parameter file."""

from __future__ import annotations

import ast
import importlib.metadata
import os
import pathlib
import re
import subprocess
import sys
import sysconfig
import tomllib

import pytest
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "social_foraging"
LAUNCH = ROOT / "launch" / "team.launch.py"
# From the ROS wheels or /opt/ros/jazzy, never pip dependencies.
ROS_MODULE = re.compile(r"^(rclpy|social_foraging_interfaces|.*_msgs|.*_interfaces)$")


def _third_party_imports() -> set[str]:
    names = set()
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "social_foraging"
            and not ROS_MODULE.match(n)}


def _requirement_pins(lines) -> dict[str, str]:
    pins = {}
    for line in lines:
        match = re.match(r"^\s*([A-Za-z0-9_.\-]+)(?:\[[^\]]*\])?==([^\s;#]+)", line)
        if match:
            pins[match.group(1).lower().replace("_", "-")] = match.group(2)
    return pins


def _project() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def test_every_third_party_import_is_a_pinned_dependency_as_in_the_lock():
    project = _project()
    declared = _requirement_pins(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        declared.update(_requirement_pins(extra))
    distributions = importlib.metadata.packages_distributions()
    missing = {}
    for module in sorted(_third_party_imports()):
        names = {d.lower().replace("_", "-") for d in distributions.get(module, [])}
        if not names & set(declared):
            missing[module] = sorted(names) or "not installed"
    assert not missing, f"imported by src/ but not in pyproject's dependencies: {missing}"
    assert all(not ROS_MODULE.match(name.replace("-", "_")) and not name.startswith("ros-")
               for name in declared), "ROS parts come from the ROS wheels or /opt/ros/jazzy"
    lock = _requirement_pins((ROOT / "requirements.lock").read_text(encoding="utf-8").splitlines())
    assert {name: pin for name, pin in declared.items() if lock.get(name) != pin} == {}


def test_the_scenarios_and_the_fastdds_profile_are_package_data():
    from social_foraging.resources import lossy_links_profile, scenario_names, scenario_path
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "scenarios/*.yaml" in package_data["social_foraging.data"]
    assert {"scenario_1", "scenario_2", "scenario_3", "team_50"} <= set(scenario_names())
    assert scenario_path("scenario_2").is_file() and SRC in scenario_path("scenario_2").parents
    assert scenario_path("some/dir/mine.yaml") == pathlib.Path("some/dir/mine.yaml")
    assert lossy_links_profile().read_text().lstrip().startswith("<?xml")


def test_the_console_script_and_the_node_executables_are_declared():
    from social_foraging.team.placement import EXECUTABLES
    assert _project()["scripts"] == {"social-foraging": "social_foraging.cli:entry_point"}
    cmake = (ROOT / "CMakeLists.txt").read_text()
    assert re.search(r"foreach\(NODE ([\w ]+)\)", cmake).group(1).split() == list(EXECUTABLES)
    for name in EXECUTABLES:
        assert hasattr(importlib.import_module(f"social_foraging.nodes.{name}"), "main")


def test_make_setup_installs_the_executables_and_the_ament_index_entry_into_the_venv():
    """As colcon would: ``ros2 run`` and ``ros2 launch`` look here (AMENT_PREFIX_PATH includes .venv)."""
    from social_foraging.team.placement import EXECUTABLES
    prefix = pathlib.Path(sys.prefix)
    if not (prefix / "share" / "ament_index").is_dir():
        pytest.skip("not in the set-up's .venv")
    assert (prefix / "share/ament_index/resource_index/packages/social_foraging").is_file()
    assert (prefix / "share/social_foraging/launch/team.launch.py").read_text() == LAUNCH.read_text()
    assert "<name>social_foraging</name>" in (prefix / "share/social_foraging/package.xml").read_text()
    for name in EXECUTABLES:
        executable = prefix / "lib" / "social_foraging" / name
        text = executable.read_text()
        assert executable.stat().st_mode & 0o111 and text.startswith(f"#!{sys.executable}")
        assert f"from social_foraging.nodes.{name} import main" in text


def test_make_setup_leaves_no_module_of_the_venv_for_a_node_process_to_compile():
    """Under PYTHONDONTWRITEBYTECODE=1 a module without a current .pyc is compiled again in every process that
    imports it: the ROS wheels' own .pyc files name their builder's source times, so each node recompiled
    about 300 modules at start until the set-up compiled them."""
    if not (pathlib.Path(sys.prefix) / "share" / "ament_index").is_dir():
        pytest.skip("not in the set-up's .venv")
    probe = ("import sys, importlib._bootstrap_external as external\n"
             "compiled = []\noriginal = external.SourceLoader.source_to_code\n"
             "def counting(self, data, path, *rest, **named):\n"
             "    compiled.append(path)\n    return original(self, data, path, *rest, **named)\n"
             "external.SourceLoader.source_to_code = counting\n"
             "import social_foraging.nodes.robot, social_foraging.nodes.world_sim, social_foraging.nodes.recorder\n"
             "from social_foraging.scenario_file import load_scenario\n"
             "from social_foraging.world.physics_world import load_kernels\n"
             "from social_foraging.resources import shipped_scenario\n"
             "load_kernels(load_scenario(shipped_scenario('scenario_2')), 0.05)\n"
             "print(repr(compiled))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True,
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    venv = sysconfig.get_paths()["purelib"]
    assert [path for path in ast.literal_eval(done.stdout.strip().splitlines()[-1]) if path.startswith(venv)] == []


def _calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def test_the_launch_file_starts_run_teams_processes_from_the_one_parameter_file():
    """Checked statically (launch_ros is not installed here): its nodes are run_team's
    ``team.placement`` processes, each a launch_ros Node of this package's executable with the
    process's namespace and arguments and the parameter file."""
    tree = ast.parse(LAUNCH.read_text())
    imported = {alias.name for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
                and node.module == "social_foraging.team.placement" for alias in node.names}
    assert {"robot_processes", "world_process", "recorder_process"} <= imported
    [node] = _calls(tree, "Node")
    keywords = {k.arg: ast.unparse(k.value) for k in node.keywords}
    assert keywords["package"] == "PACKAGE" and 'PACKAGE = "social_foraging"' in LAUNCH.read_text()
    assert keywords["executable"] == "process.executable"
    assert keywords["namespace"] == "process.namespace"
    assert keywords["arguments"] == "list(process.arguments)"
    assert keywords["ros_arguments"] == "process.ros_args(params_file, namespace=False)"
    assert "OnProcessExit" in LAUNCH.read_text()       # the launch ends with world_sim
    arguments = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")}
    assert arguments == {"params_file", "robots_per_process", "record", "bag", "view"}


def test_run_teams_processes_are_the_installed_executables_in_their_namespaces(tmp_path):
    from social_foraging.team.placement import (EXECUTABLES, recorder_process, robot_processes,
                                                world_process)
    params = tmp_path / "team_params.yaml"
    single = robot_processes([1, 2, 3], 1)
    assert [p.ros_arguments(params) for p in single] == [
        ["--ros-args", "-r", f"__ns:=/robot_{k}", "--params-file", str(params)] for k in (1, 2, 3)]
    [grouped] = robot_processes([1, 2, 3], 5)
    assert grouped.ros_arguments(params) == ["--robots", "1,2,3", "--ros-args", "--params-file", str(params)]
    recorder = recorder_process(tmp_path / "b.mcap", tmp_path / "s.yaml", ["/clock", "/world/trial"])
    assert 'topics:=["/clock", "/world/trial"]' in recorder.ros_arguments(params)
    assert "--params-file" not in recorder.ros_arguments(params)
    # After the file and naming the node: the file's /world_sim section would outrank a plain -p.
    assert world_process(recorder_waited_for=False).ros_arguments(params) == [
        "--ros-args", "--params-file", str(params), "-p", 'world_sim:recorder_topics:=""']
    assert {p.executable for p in [*single, grouped, recorder, world_process()]} <= set(EXECUTABLES)


def test_the_launch_description_loads_where_launch_ros_is_installed(tmp_path):
    pytest.importorskip("launch_ros", reason="launch_ros is not installed (check by hand: DEVELOPERS.md)")
    import importlib.util

    from launch import LaunchContext
    spec = importlib.util.spec_from_file_location("team_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    context = LaunchContext()
    params = ROOT / "config" / "team_params.yaml"
    for name, value in {"params_file": str(params), "robots_per_process": "2", "record": "false", "bag": ""}.items():
        context.launch_configurations[name] = value
    nodes = module._team(context)
    assert len(nodes) == 3 + 1   # robots 1-2, 3-4, 5, then world_sim


def _normalised(document: dict, scenario_dir: pathlib.Path, run_dir: pathlib.Path) -> dict:
    """The example's form: the scenario relative to the repository, a run's own files left out."""
    for section in document.values():
        parameters = section["ros__parameters"]
        for key, value in parameters.items():
            if isinstance(value, str) and value.startswith(str(scenario_dir)):
                parameters[key] = "config/scenarios/" + pathlib.Path(value).name
            elif isinstance(value, str) and (value.startswith(str(run_dir)) or key == "policy_file"):
                parameters[key] = ""
    return document


def test_the_example_parameter_file_is_what_params_only_writes_for_scenario_2(tmp_path):
    from social_foraging.core.condition import CONDITIONS
    from social_foraging.resources import scenario_path
    from social_foraging.scenario_file import load_scenario
    from social_foraging.team.options import TeamOptions
    from social_foraging.team.plan import prepare_team
    from social_foraging.team.policy import train_policy
    scenario_file = scenario_path("scenario_2")
    policy = train_policy(load_scenario(scenario_file), CONDITIONS["social"](), 0, 20, tmp_path / "p.npz")
    run_dir = tmp_path / "run"
    plan = prepare_team(TeamOptions(policy=policy, record=False, run_dir=run_dir, results=tmp_path / "results"),
                        say=lambda *_: None)
    written = _normalised(yaml.safe_load(plan.team_params.read_text()), scenario_file.parent, run_dir)
    assert written == yaml.safe_load((ROOT / "config" / "team_params.yaml").read_text())


def _command_line(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", "import sys; from social_foraging.cli import entry_point; "
                           "sys.argv[0] = 'social-foraging'; entry_point()", *argv],
                          capture_output=True, text=True, timeout=120)


def test_every_command_says_what_it_does_with_an_example():
    from social_foraging.cli import COMMANDS, GROUPS
    top = _command_line("--help")
    assert top.returncode == 0 and "example:" in top.stdout
    modules = {(name,): module for name, module in COMMANDS.items()}
    modules.update({(group, name): module for group, (_, members) in GROUPS.items() for name, module in members.items()})
    for path, module_name in modules.items():
        shown = _command_line(*path, "--help")
        module = importlib.import_module(f"social_foraging.cli.{module_name}")
        assert shown.returncode == 0, (path, shown.stderr)
        assert module.DESCRIPTION.split("\n")[0].split(":")[0] in " ".join(shown.stdout.split()), path
        assert f"example:\n  {module.EXAMPLE}" in shown.stdout, path
        assert "social-foraging " + " ".join(path) + " " in module.EXAMPLE, path


def test_a_bad_command_line_is_one_line_and_exit_2():
    for argv in (["team", "--trials", "many"], ["no-such-job"], ["bag", "analyze"]):
        done = _command_line(*argv)
        assert done.returncode == 2 and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, argv


def test_the_command_lines_help_imports_no_numba_ros_or_plotting_library():
    # --help is what a user runs first; it must answer at once, not after numba's 0.3 s import.
    probe = ("import sys, social_foraging.cli as cli\n"
             "try:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
             "print(sorted(m for m in ('numba', 'rclpy', 'matplotlib', 'pymunk') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip().splitlines()[-1] == "[]"


@pytest.mark.parametrize("argv", [["--help"], ["team", "--trials", "0"], ["team", "--scenario", "no_such"],
                                  ["hosts", "--hosts", "9"], ["bag", "analyze", "no_such.mcap"]])
def test_the_console_script_answers_help_and_bad_input_without_loading_numba_or_ros(argv):
    # The console script's entry point, as the installed `social-foraging` runs it: it also chooses numba's
    # reference counts for its process, which must wait until numba is needed.
    probe = ("import sys\nfrom social_foraging.cli import entry_point\nsys.argv = ['social-foraging', *sys.argv[1:]]\n"
             "try:\n    entry_point()\nexcept SystemExit as stop:\n    code = stop.code\n"
             "print(code, sorted(m for m in ('numba', 'rclpy', 'matplotlib', 'pymunk') if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe, *argv], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip().splitlines()[-1] == ("0 []" if argv == ["--help"] else "2 []"), done.stderr
    assert "Traceback" not in done.stderr
