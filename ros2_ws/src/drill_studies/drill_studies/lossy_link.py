"""Reliability attack 10: a lossy link, in a network namespace with iptables dropping packets."""

import os
import subprocess
import time
from pathlib import Path

from drill_bringup import processes
from drill_tools.bag import BagError, read_integrity

from .reliability_rig import LOCKSTEP_SHORT, Outcome, executable, final_counters, recorded_states


# -- 10. a lossy link
# -----------------------------------------------------------------------------------
LOSS_PROBABILITIES = (0.001, 0.01, 0.05, 0.2)


def netns_unavailable() -> str | None:
    """Why the lossy-link study cannot run here (None: it can)."""
    import shutil
    if os.geteuid() != 0:
        return "needs root (ip netns, iptables)"
    for tool in ("ip", "iptables", "unshare"):
        if shutil.which(tool) is None:
            return f"{tool} not installed (Debian packages iproute2, iptables, util-linux)"
    return None


class LossyNamespace:
    """A network namespace of our own with only loopback, dropping UDP on it at random with
    iptables."""

    def __init__(self) -> None:
        self.name = f"drill_loss_{os.getpid()}"

    def __enter__(self) -> "LossyNamespace":
        subprocess.run(["ip", "netns", "add", self.name], check=True, capture_output=True)
        self._ns(["ip", "link", "set", "lo", "up"])
        return self

    def _ns(self, cmd: list[str]) -> subprocess.CompletedProcess:
        return subprocess.run(["ip", "netns", "exec", self.name, *cmd], check=True,
                              capture_output=True, text=True)

    def set_loss(self, probability: float) -> None:
        """Drop this share of the namespace's incoming UDP packets (iptables, 0: none)."""
        self._ns(["iptables", "-F", "INPUT"])
        if probability > 0:
            self._ns(["iptables", "-A", "INPUT", "-i", "lo", "-p", "udp", "-m", "statistic",
                      "--mode", "random", "--probability", f"{probability:g}", "-j", "DROP"])

    def dropped(self) -> int:
        """UDP packets dropped so far by the rule."""
        out = self._ns(["iptables", "-L", "INPUT", "-v", "-x", "-n"]).stdout.splitlines()
        return sum(int(ln.split()[0]) for ln in out[2:] if "DROP" in ln)

    def udp_datagrams(self) -> int:
        """UDP datagrams delivered in this namespace so far (its /proc/net/snmp ``Udp:
        InDatagrams``)."""
        rows = [ln.split() for ln in self._ns(["cat", "/proc/net/snmp"]).stdout.splitlines()
                if ln.startswith("Udp:")]
        return int(rows[1][rows[0].index("InDatagrams")])

    def run(self, args: list[str], timeout: float,
            env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
        """A command inside the namespace, on UDP only.

        rmw_fastrtps with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` always adds Fast DDS's
        shared-memory transport (``FASTDDS_BUILTIN_TRANSPORTS`` and XML profiles do not remove it),
        and a network namespace shares /dev/shm: samples would ride shared memory, past iptables.
        The command therefore runs in a mount namespace of its own whose /dev/shm is an empty
        read-only tmpfs: every participant fails to register the SHM transport (Fast DDS logs
        "Unable to Register SHM Transport") and talks UDP over this namespace's loopback, data
        and discovery alike. The mount is private to the command; the host's /dev/shm is untouched.
        """
        inner = 'mount -t tmpfs -o ro,size=4k drill_no_shm /dev/shm && exec "$@"'
        return subprocess.run(["ip", "netns", "exec", self.name, "unshare", "--mount",
                               "--propagation", "private", "sh", "-c", inner, "sh", *args],
                               capture_output=True, text=True,
                              env=processes.node_env(env), timeout=timeout)

    def __exit__(self, *exc) -> None:
        subprocess.run(["ip", "netns", "delete", self.name], capture_output=True)


def _latencies_ms(bag: Path) -> tuple[float, float]:
    """State-to-answer latency the recorder measured on its wall clock: 99th percentile and maximum
    [ms]."""
    lat = read_integrity(bag).get("state_to_command_ms") or {}
    p99, mx = lat.get("p99"), lat.get("max")
    return (float("nan") if p99 is None else float(p99), float("nan") if mx is None else float(mx))


def lossy_link_profile() -> Path:
    """The Fast DDS profile for a lossy link (20 ms heartbeats): share/drill_bringup/config."""
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory("drill_bringup")) / "config" / "fastdds_lossy_link.xml"


# the Fast DDS defaults are shown once, at this loss, to say why the profile is needed
DEFAULTS_LOSS = 0.05


def lossy_link(work: Path, probabilities=LOSS_PROBABILITIES,
               modes: tuple[str, ...] = ("lockstep", "realtime", "realtime 1 kHz",
                                         "lockstep, Fast DDS defaults",
                                         "realtime, Fast DDS defaults")) -> Outcome:
    """Plant, controllers and recorder over UDP on a loopback that drops packets at random.

    Every mode but the "Fast DDS defaults" ones runs with :func:`lossy_link_profile`; those two run
    the clean link and ``DEFAULTS_LOSS`` only, and are reported, not judged.
    """
    import yaml
    o = Outcome("10", "UDP loopback dropping packets at random (network namespace, iptables, no "
                      "shared memory): "
                      + ", ".join(f"{p:.1%}" for p in probabilities),
                "lockstep: bit-identical to the clean run up to 5 %, bag complete (beyond: any "
                "difference flagged as a timeout); realtime: degrades measurably and reports what "
                "it lost")
    why = netns_unavailable()
    if why:
        o.observed = f"not run: {why}"
        o.details["skipped"] = why
        return o
    profile = {"FASTDDS_DEFAULT_PROFILES_FILE": str(lossy_link_profile())}
    # a switch changes the plant's content filter, which reaches the incoming controller's writer
    # by (lossy) discovery: lockstep waits longer than a discovery repair (PDP announces every 3 s)
    lossy_lockstep = {**LOCKSTEP_SHORT,
                      "plant": {**LOCKSTEP_SHORT["plant"], "node": {"lockstep_timeout": 10.0}}}
    files = {"lockstep": (lossy_lockstep, "lockstep"), "realtime": (LOCKSTEP_SHORT, "realtime"),
             # 1 kHz: the watchdog (3 periods) is 3 ms, shorter than a DDS repair may take
             "realtime 1 kHz": ({**LOCKSTEP_SHORT, "duration": 3.0, "control_period": 0.001,
                                 "plant": {"preset": "liu", "step": 0.001},
                                 "timeline": [{"time": 0.0, "activate": "constant"},
                                              {"time": 1.0, "activate": "smc3"},
                                              {"time": 2.0, "weight_on_bit": 40000.0}]},
                                              "realtime")}
    rows, problems = [], []
    refs: dict[str, list] = {}
    with LossyNamespace() as ns:
        for mode in modes:
            defaults = mode.endswith(", Fast DDS defaults")
            spec, clock = files[mode.removesuffix(", Fast DDS defaults")]
            sc_file = work / f"lossy_{clock}_{spec['control_period']:g}.yaml"
            sc_file.write_text(yaml.safe_dump(spec, sort_keys=False))
            expected = int(round(spec["duration"] / spec["control_period"])) + 1
            for p in (0.0,) + ((DEFAULTS_LOSS,) if defaults else tuple(probabilities)):
                ns.set_loss(p)
                bag = work / f"{mode.replace(' ', '_').replace(',', '')}_{p:g}"
                t0, udp0 = time.monotonic(), ns.udp_datagrams()
                r = ns.run([executable("drill_bringup", "scenario"), str(sc_file), "--mode", clock,
                            "--bag", str(bag)], timeout=600, env=None if defaults else profile)
                row = {"mode": mode, "loss": p, "states_expected": expected,
                       "exit_code": r.returncode,
                       "dropped_packets": ns.dropped(), "udp_datagrams": ns.udp_datagrams() - udp0,
                       "wall_s": time.monotonic() - t0, "judged": not defaults,
                       # the runner's one-line verdict (the log tails it quotes follow it)
                       "error": ([ln for ln in r.stderr.splitlines() if ln.startswith("scenario:")]
                                 or r.stderr.strip().splitlines())[-1:]}
                try:
                    st = recorded_states(bag)
                    verdict = read_integrity(bag)
                    counters = final_counters(bag)
                    row.update(states=len(st), complete=verdict.get("complete"),
                               fallback_steps=counters.get("fallback_steps"),
                               timeouts=counters.get("timeouts"), problems=verdict.get("problems"))
                    row["latency_p99_ms"], row["latency_max_ms"] = _latencies_ms(bag)
                    stream = [(m.sequence, tuple(m.velocities), m.applied_torque) for m in st]
                    if clock == "lockstep":
                        refs.setdefault(clock, stream)
                        row["identical_to_clean"] = stream == refs[clock]
                except BagError as exc:
                    row.update(states=0, complete=False, error=[str(exc)[:200]])
                rows.append(row)
                if defaults:
                    continue
                if clock == "lockstep":
                    # required up to 5 % (issue 14); beyond, a lost exchange that DDS repairs only
                    # after lockstep_timeout must at least show as a flagged timeout, never as a
                    # silent difference
                    identical_or_flagged = (row.get("identical_to_clean")
                                            or (p > 0.05 and (row.get("timeouts") or 0) > 0))
                    if not (r.returncode == 0 and row.get("complete") and identical_or_flagged):
                        # the runner's message quotes the logs: what a CI keeps of a failure
                        tail = "\n".join(r.stderr.strip().splitlines()[-60:])
                        problems.append(f"lockstep at {p:.1%}: exit {r.returncode}, identical "
                                        f"{row.get('identical_to_clean')}, complete "
                                        f"{row.get('complete')}, timeouts {row.get('timeouts')}, "
                                        f"record problems {row.get('problems')}\n{tail}")
                if clock == "realtime" and p <= 0.05 and r.returncode != 0 and row.get("complete"):
                    problems.append(
                        f"realtime at {p:.1%} failed with a complete record: {row['error']}")
                # samples must ride UDP (state and answer, each heard by two readers, every step)
                if row["udp_datagrams"] < 2 * expected:
                    problems.append(f"{mode} at {p:.1%}: only {row['udp_datagrams']} UDP "
                                    f"datagrams for {expected} states: the samples did not cross "
                                    "the lossy loopback")
    o.details["rows"] = rows
    judged = [r for r in rows if r["judged"]]
    o.states_expected = sum(r["states_expected"] for r in judged)
    o.states_recorded = sum(r.get("states", 0) for r in judged)
    o.ok = not problems
    o.observed = "; ".join(problems) if problems else "; ".join(
        f"{r['mode']} {r['loss']:.1%}: {r['dropped_packets']} of "
        f"{r['udp_datagrams'] + r['dropped_packets']} UDP packets dropped, "
        f"{r.get('states')}/{r['states_expected']} states, fallback {r.get('fallback_steps')}, "
        f"p99 {r.get('latency_p99_ms', float('nan')):.1f} ms, exit "
        f"{r['exit_code']}" for r in rows if r["loss"] > 0)
    return o
