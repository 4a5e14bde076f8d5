"""``ros2 run drill_bringup conformance NODE_NAME`` against running nodes: the contract's example,
its broken variants (examples/drill_example_controller) and one of ours."""
import re

import pytest

from graph import Graph

LINE = re.compile(r"^(PASS|FAIL) (\w+) +(.*)$", re.M)
CLAUSES = (["join", "name", "qos", "answers_once", "sequence_and_stamp", "publisher",
            "torque_finite", "activation", "inactive", "switch_back", "new_run", "non_finite",
            "deadline_100hz", "deadline_1khz"])
#: a Python round trip within 3.5 ms for 99 % of 2,000 states: met on a quiet 2-core host, not with
#: a core
#: busy (docs/controller_contract.md, section 11); the verdict is this host's, not the controller's
HOST_BOUND = {"deadline_1khz"}


def conformance(g, node, wait=60):
    proc = g.start("conformance", "drill_bringup", "conformance", node, "--wait", str(wait))
    rc = proc.wait(240)
    out = g.log("conformance")
    return rc, {m.group(2): m.group(1) for m in LINE.finditer(out)}, out


def check_controller(tmp_path, executable, *args, node="my_pi", clause=None,
                     package="drill_example_controller"):
    with Graph(tmp_path) as g:
        ctl = g.start("controller", package, executable, *args)
        rc, verdicts, out = conformance(g, node)
        assert ctl.poll() is None, g.log("controller")[-1500:]
    assert list(verdicts) == CLAUSES, out
    failed = {c for c, v in verdicts.items() if v == "FAIL"}
    if clause:
        assert clause in failed, out
    assert failed - {clause} <= HOST_BOUND, out
    assert rc == (1 if failed else 0), out
    assert out.rstrip().endswith(f"passes all {len(CLAUSES)} clauses" if not failed
                                 else ", ".join(sorted(failed, key=CLAUSES.index)))


def test_the_contract_example_conforms(tmp_path):
    check_controller(tmp_path, "my_pi")


@pytest.mark.slow
def test_a_controller_that_carries_state_across_runs_fails_new_run_only(tmp_path):
    check_controller(tmp_path, "broken_pi", "carry", clause="new_run")


@pytest.mark.slow
@pytest.mark.parametrize("fault,clause", [
    ("twice", "answers_once"), ("sequence", "sequence_and_stamp"), ("late", "deadline_1khz")])
def test_each_broken_example_fails_its_own_clause(tmp_path, fault, clause):
    check_controller(tmp_path, "broken_pi", fault, clause=clause)


@pytest.mark.slow
def test_our_smc3_node_conforms(tmp_path):
    check_controller(tmp_path, "smc3", node="smc3", package="drill_controller")


def test_an_absent_node_exits_2_in_one_line(tmp_path):
    with Graph(tmp_path) as g:
        rc, verdicts, out = conformance(g, "nobody_here", wait=2)
    assert rc == 2 and not verdicts
    assert out.strip() == ("conformance: no node named 'nobody_here' appeared in 2 s "
                           "(ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE must be the "
                           "controller's)")
