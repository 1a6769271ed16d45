#!/usr/bin/env python3
"""--print-config of one example: every key has a meaning, the shipped sample configuration
(examples/configs/NAME.json) is what --print-config prints now, and a run with that file is the
same run as one without it (the logs are byte for byte the same); and a run's own record
(NAME_meta.json: the resolved configuration, version, commit) runs again as it ran.

usage: print_config_test.py BINARY SOURCE_DIR NAME [--update]
  --update  write examples/configs/NAME.json from --print-config instead of checking it
"""
import difflib
import json
import pathlib
import re
import subprocess
import sys
import tempfile

# A short run is enough to show that every value read back is the default: the same settings
# on both sides, and the logs must match to the byte.
SHORT_RUN = {
    "door": ["--set", "task.duration=3"],
    "valve": ["--set", "task.duration=3"],
    "valve_disturbance": ["--set", "task.duration=3"],
    "free_flight": ["--set", "duration=1"],
}


def without_machine_values(text):
    # "(now 2)" after a default that follows the machine or other keys is not the file's to fix.
    return re.sub(r" \(now [^)]*\)$", "", text, flags=re.M)


def without_wall_times(log):
    # Columns of measured wall-clock times (free flight's optimization_s, the plans'
    # optimization_seconds) differ from run to run; everything else must not.
    lines = log.decode().splitlines()
    if not lines:
        return log
    header = lines[0].split(",")
    drop = [i for i, name in enumerate(header) if name.startswith("optimization_s")]
    return "\n".join(",".join(v for i, v in enumerate(line.split(",")) if i not in drop)
                     for line in lines).encode()


# Whether the example writes NAME_plans.csv and NAME_meta.json beside its log (the interaction
# examples do; the free-flight loop has no runtime, so neither).
RECORDS_ITSELF = {"door": True, "valve": True, "valve_disturbance": True, "free_flight": False}


def main():
    binary, source, name = sys.argv[1], pathlib.Path(sys.argv[2]), sys.argv[3]
    update = "--update" in sys.argv[4:]
    shipped = source / "examples" / "configs" / f"{name}.json"
    printed = subprocess.run([binary, "--print-config"], check=True, capture_output=True,
                             text=True).stdout
    if "(no description)" in printed:
        missing = [l for l in printed.splitlines() if "(no description)" in l]
        sys.exit(f"{name}: keys without a meaning in examples/common/key_meanings.hpp:\n" +
                 "\n".join(missing))
    if update:
        shipped.write_text(printed)
        print(f"wrote {shipped}")
        return
    if not shipped.exists():
        sys.exit(f"{shipped} is missing; write it with: {sys.argv[0]} {binary} {source} {name} --update")
    expected = without_machine_values(shipped.read_text())
    actual = without_machine_values(printed)
    if expected != actual:
        diff = "".join(difflib.unified_diff(expected.splitlines(True), actual.splitlines(True),
                                            str(shipped), "--print-config"))
        sys.exit(f"{shipped} is not what --print-config prints now; regenerate it with\n"
                 f"  {sys.argv[0]} {binary} {source} {name} --update\n{diff}")
    with tempfile.TemporaryDirectory() as folder:
        logs = {}
        for label, extra in (("defaults", []), ("file", ["--config", str(shipped)])):
            out = pathlib.Path(folder) / f"{label}.csv"
            run = subprocess.run([binary, "--quiet", "--output", str(out), *extra,
                                  *SHORT_RUN[name]], capture_output=True, text=True)
            if run.returncode not in (0, 1):  # 1: the short run fails its task, as it should
                sys.exit(f"{name} {' '.join(extra)}: exit {run.returncode}\n{run.stderr}")
            logs[label] = [without_wall_times(out.read_bytes())]
            plans = out.with_name(f"{label}_plans.csv")
            if RECORDS_ITSELF[name]:
                if not plans.exists():
                    sys.exit(f"{name} {' '.join(extra)}: no {plans.name} beside the log")
                logs[label].append(without_wall_times(plans.read_bytes()))
        if not logs["defaults"][0]:
            sys.exit(f"{name}: the run wrote an empty log")
        if logs["defaults"] != logs["file"]:
            sys.exit(f"{name}: the run with {shipped.name} differs from the run without it")
        meta_path = pathlib.Path(folder) / "defaults_meta.json"
        if RECORDS_ITSELF[name]:  # the interaction examples record themselves
            if not meta_path.exists():
                sys.exit(f"{name}: no {meta_path.name} beside the log")
            meta = json.loads(meta_path.read_text())
            for field in ("config", "commit", "amppi_version", "solver_seed"):
                if field not in meta:
                    sys.exit(f"{name}: _meta.json has no '{field}'")
            replay_config = pathlib.Path(folder) / "replay.json"
            replay_config.write_text(json.dumps(meta["config"]))
            out = pathlib.Path(folder) / "replay.csv"
            run = subprocess.run([binary, "--quiet", "--output", str(out), "--config",
                                  str(replay_config)], capture_output=True, text=True)
            if run.returncode not in (0, 1):
                sys.exit(f"{name} --config (from _meta.json): exit {run.returncode}\n{run.stderr}")
            replayed = [without_wall_times(out.read_bytes()),
                        without_wall_times(out.with_name("replay_plans.csv").read_bytes())]
            if replayed[0] != logs["defaults"][0]:
                sys.exit(f"{name}: the run from its own _meta.json differs from the run")
            if replayed[1] != logs["defaults"][1]:
                sys.exit(f"{name}: the plans of the run from its own _meta.json differ")
    print(f"{name}: {shipped.name} matches --print-config and runs as the defaults do")


if __name__ == "__main__":
    main()
