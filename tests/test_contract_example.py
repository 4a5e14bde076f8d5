"""The controller of docs/controller_contract.md, run as written against a lockstep plant."""
import json
import re
import sys
from pathlib import Path

from drill_msgs.msg import RunStatus
from graph import LATCHED, Graph, Listener

ROOT = Path(__file__).resolve().parents[1]


def test_the_contract_example_drives_a_lockstep_run_cleanly(tmp_path):
    doc = (ROOT / "docs" / "controller_contract.md").read_text()
    code = re.search(r"## 8\. .*?```python\n(.*?)```", doc, re.S).group(1)
    assert "drill_plant" not in code and "drill_controller" not in code, "the example imports only drill_msgs"
    (tmp_path / "my_pi.py").write_text(code)
    lis = Listener({"/drill/run_status": (RunStatus, LATCHED)}, name="contract_watch")
    try:
        with Graph(tmp_path) as g:
            ctl = g.start_command("my_pi", [sys.executable, str(tmp_path / "my_pi.py")])
            plant = g.start("plant", "drill_plant", "plant", "--ros-args", "-p", "clock_mode:=lockstep",
                            "-p", "duration:=2.0", "-p", "initial_controller:=my_pi", "-p", "wait_for_start:=true")
            # the run is short: started once this listener hears the plant's latched status
            lis.wait_matched("/drill/run_status", 30)
            assert lis.start_plant(), "the plant refused /drill/start"
            assert plant.wait(120) == 0, g.log("plant")[-1500:]
            lis.wait_for(lambda: (st := lis.get("/drill/run_status")) and st[-1].state == RunStatus.STATE_COMPLETED,
                         30, "the completed run status")
            assert ctl.poll() is None, "the example controller died"
    finally:
        lis.close()
    counters = json.loads(lis.get("/drill/run_status")[-1].counters)
    assert lis.get("/drill/run_status")[-1].last_sequence == 200
    for key in ("fallback_steps", "timeouts", "commands_rejected", "commands_duplicate", "commands_spoofed",
                "commands_late", "commands_future"):
        assert counters.get(key, 0) == 0, (key, counters)
