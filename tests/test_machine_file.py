"""Machine files: the shipped example reads, and each bad field is refused by name."""

from __future__ import annotations

from pathlib import Path

import pytest

import stewart
from stewart.machine import MachineFileError, load_machine
from stewart.scenario import ScenarioError, load_scenario

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "machines" / "sim.toml"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "m.toml"
    path.write_text(text, encoding="utf-8")
    return path


GOOD = """
platform = "reference"
period = 0.01
[bus]
interface = "virtual"
channel = "x"
[drives]
node_ids = [1, 2, 3, 4, 5, 6]
"""


def test_the_shipped_example_reads() -> None:
    m = load_machine(EXAMPLE)
    assert m.period == 0.01 and m.node_ids == (1, 2, 3, 4, 5, 6)
    assert m.bus.interface == "socketcan" and m.bus.bitrate == 1_000_000
    assert m.master["following_error_limit"] == 0.005
    assert m.platform().min_length == stewart.load_platform("reference").min_length
    assert m.files()[0] == EXAMPLE or m.files()[0].resolve() == EXAMPLE


def test_a_minimal_file_takes_the_defaults(tmp_path: Path) -> None:
    m = load_machine(write(tmp_path, GOOD))
    assert m.master == {} and m.controller == {} and m.bus.bitrate is None
    assert m.bus.sdo_timeout == 1.0 and m.sim_channel == "stewart-sim"


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ("period = 0.01", "`period` is missing"),
        ("period = -1.0", r"`period` must be > 0"),
        ("node_ids = [1, 2, 3, 4, 5, 6]\n", "`drives.node_ids` is missing"),
        ("node_ids = [1, 2, 3, 4, 5, 6]", "X"),
    ],
)
def test_missing_or_bad_top_fields_are_named(tmp_path: Path, change: str, match: str) -> None:
    if match == "X":
        text = GOOD.replace(change, "node_ids = [1, 2, 3, 4, 5, 5]")
        match = r"`drives.node_ids` must be six distinct node ids"
    elif "missing" in match:
        text = GOOD.replace(change, "")
    else:
        text = GOOD.replace("period = 0.01", change)
    with pytest.raises(MachineFileError, match=match):
        load_machine(write(tmp_path, text))


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("offsets = [1.2, 1.2]", r"`drives.offsets` must have 6 values, got 2 values given"),
        ('offsets = [1.2, 1.2, 1.2, 1.2, 1.2, "a"]', r"`drives.offsets\[5\]` must be a finite"),
        ("rated_current = 0.0", r"`drives.rated_current` must be > 0"),
        ("following_error_limit = nan", r"`drives.following_error_limit` must be a finite"),
        ("max_missed_cycles = 1.5", r"`drives.max_missed_cycles` must be a whole number"),
        ("watchdog_periods = 0.5", r"`drives.watchdog_periods` must be >= 1"),
        ("max_step = true", r"`drives.max_step` must be a finite number, got a boolean"),
        ("brake = 1", r"unknown field `drives.brake`"),
    ],
)
def test_bad_drive_fields_are_named(tmp_path: Path, line: str, match: str) -> None:
    with pytest.raises(MachineFileError, match=match):
        load_machine(write(tmp_path, GOOD + line + "\n"))


def test_bad_bus_and_unknown_tables_are_named(tmp_path: Path) -> None:
    with pytest.raises(MachineFileError, match=r"`bus.channel` is missing"):
        load_machine(write(tmp_path, GOOD.replace('channel = "x"', "")))
    with pytest.raises(MachineFileError, match=r"`bus.bitrate` must be a whole number"):
        load_machine(write(tmp_path, GOOD.replace('channel = "x"', 'channel = "x"\nbitrate = 0')))
    with pytest.raises(MachineFileError, match=r"unknown field `wiring`"):
        load_machine(write(tmp_path, GOOD + "[wiring]\na = 1\n"))
    with pytest.raises(MachineFileError, match=r"`bus` must be a table"):
        load_machine(write(tmp_path, "period = 0.01\nbus = 3\n[drives]\nnode_ids = [1]\n"))
    with pytest.raises(MachineFileError, match="cannot read"):
        load_machine(tmp_path / "absent.toml")
    with pytest.raises(MachineFileError, match="m.toml"):
        load_machine(write(tmp_path, "period = = 1"))


def test_controller_sections_are_a_scenarios_and_refused_by_field(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"m.toml.*`impedance.mass` must have 6 values"):
        load_machine(write(tmp_path, GOOD + "[impedance]\nmass = [1.0, 2.0]\n"))
    m = load_machine(write(tmp_path, GOOD + "[supervisor]\ncontact_force_limit = 90.0\n"))
    # A scenario run on the machine lays its sections over the machine's, field by field.
    push = load_scenario("push")
    with pytest.raises(MachineFileError, match=r"`controller.period` is 0.001 s.*0.01 s"):
        m.controller_scenario(push)
    push.set("controller.period", 0.01)
    merged = m.controller_scenario(push)
    assert merged.get("supervisor.contact_force_limit") == 90.0
    assert merged.get("impedance.stiffness") == push.get("impedance.stiffness")
    assert merged.get("controller.period") == 0.01
    push.set("supervisor.contact_force_limit", 120.0)
    assert m.controller_scenario(push).get("supervisor.contact_force_limit") == 120.0


LIMITS = "[limits]\nmax_leg_speed = 0.1\nbase_joint_max_angle = 0.5\n"


def test_the_limits_are_the_machine_s_layer_and_a_refusal_names_it(tmp_path: Path, capsys) -> None:
    # [limits] takes the platform file's keys: a move the platform file passes is refused by
    # the machine file's 0.1 m/s, named as its layer; a session's tighter limit takes over.
    from stewart.cli import main
    from stewart.workspace import validate_move

    m = load_machine(write(tmp_path, GOOD + LIMITS))
    assert m.limits == {"max_leg_speed": 0.1, "base_joint_max_angle": 0.5}
    home, end = ([0.0, 0.0, 1.6], [0.0, 0.0, 0.0]), ([0.3, 0.0, 1.6], [0.0, 0.0, 0.0])
    platform = m.platform()
    assert validate_move(platform, home, end, 2.0).ok
    move = validate_move(platform, home, end, 2.0, machine_limits=m.limits)
    (why,) = move.reasons()
    assert (why.name, why.layer) == ("leg_speed", "machine file")
    layers = {c.name: c.layer for c in move.checks}
    assert layers["base_joint_angle"] == "machine file"  # 0.5 rad, tighter than 0.6
    assert layers["platform_joint_angle"] == "platform file"
    tighter = validate_move(
        platform, home, end, 2.0, limits={"max_leg_speed": 0.05}, machine_limits=m.limits
    )
    assert [(c.name, c.layer) for c in tighter.reasons()] == [("leg_speed", "session")]
    argv = ["check-move", "--machine", str(m.source), "--duration", "2"]
    argv += ["--from", "0", "0", "1.6", "0", "0", "0", "--to", "0.3", "0", "1.6", "0", "0", "0"]
    assert main(argv) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("refused: leg_speed at ")
    assert out.splitlines()[-1].endswith("(machine file)")
    # The controller's sections carry them as the machine's layer, not the scenario's.
    push = load_scenario("push").set("controller.period", 0.01)
    merged = m.controller_scenario(push)
    assert merged.get("controller.machine_limits") == m.limits
    assert merged.get("controller.limits") is None
    from stewart.controller import load_controller

    load_controller(merged, platform)  # the core takes them


@pytest.mark.parametrize(
    ("line", "match"),
    [
        ("max_speed = 0.1", "unknown field `limits.max_speed`"),
        ("max_leg_speed = -0.1", r"`limits.max_leg_speed` must be > 0"),
        ("max_leg_speed = 'fast'", r"`limits.max_leg_speed` must be a finite number"),
    ],
)
def test_bad_limits_are_named(tmp_path: Path, line: str, match: str) -> None:
    with pytest.raises(MachineFileError, match=match):
        load_machine(write(tmp_path, GOOD + "[limits]\n" + line + "\n"))


def test_a_limit_out_of_the_core_s_range_is_refused_by_name(tmp_path: Path) -> None:
    from stewart._core import ParameterError
    from stewart.controller import load_controller

    m = load_machine(write(tmp_path, GOOD + "[limits]\nbase_joint_max_angle = 4.0\n"))
    push = load_scenario("push").set("controller.period", 0.01)
    with pytest.raises(ParameterError, match="base_joint_max_angle"):
        load_controller(m.controller_scenario(push), m.platform())
