"""The key registry: a fleet's per-robot keys under each robot's name, the rest under the run's."""

import pytest

from services.bus import BusConfig
from services.bus.keys import KEYS, Keys, spec_of


def test_a_one_robot_run_keeps_every_key_under_its_name():
    keys = Keys("robot0")
    assert keys.scan == "sapling/robot0/sim/scan"
    assert keys.clock == "sapling/robot0/sim/clock"
    assert keys.query("plan") == "sapling/robot0/rpc/plan"


def test_a_fleet_member_s_own_keys_live_under_its_name_and_the_shared_ones_under_the_run_s():
    keys = Keys("robot0", member="robot1")
    assert keys.scan == "sapling/robot1/sim/scan"
    assert keys.cmd_base == "sapling/robot1/cmd/base"
    assert keys.nav_status == "sapling/robot1/nav/status"
    assert keys.of("frontiers", "local") == "sapling/robot1/explore/frontiers/local"
    assert keys.clock == "sapling/robot0/sim/clock"
    assert keys.map_update == "sapling/robot0/map/update"
    assert keys.query("plan") == "sapling/robot0/rpc/plan"
    assert keys.alive("controller") == "sapling/robot0/alive/controller/*"
    assert keys.member("robot2").odom == "sapling/robot2/sim/odom"
    assert Keys("robot0").member("robot0").odom == "sapling/robot0/sim/odom"


def test_every_key_is_either_the_run_s_or_a_robot_s_and_any_robot_s_key_is_recognised():
    assert {s.scope for s in KEYS.values()} == {"run", "robot"}
    assert spec_of("sapling/robot7/sim/odom").name == "odom"
    assert not any(s.scope == "robot" and s.kind == "query" for s in KEYS.values())  # rpc goes to the run


def test_a_member_name_that_is_no_key_chunk_is_refused():
    with pytest.raises(ValueError, match="member name"):
        Keys("robot0", member="a/b")


def test_the_member_comes_from_the_environment():
    cfg = BusConfig.from_env({"SAPLING_ROBOT": "fleet", "SAPLING_MEMBER": "robot2"})
    assert (cfg.robot, cfg.member) == ("fleet", "robot2")
