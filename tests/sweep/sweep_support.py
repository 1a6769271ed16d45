"""What the tests of scripts/sweep.py share: the script in-process and as a program, families
files in a temporary folder, and a fake build folder whose examples are small Python scripts.

Each test file takes the repository's root as its first argument (ctest passes it), else the
checkout it lies in."""
import importlib.util
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def root_from_argv():
    """The repository root, taken off sys.argv so that unittest does not read it."""
    if len(sys.argv) > 1 and not sys.argv[1].startswith("-"):
        return os.path.abspath(sys.argv.pop(1))
    return os.path.abspath(os.path.join(HERE, "..", ".."))


def load_sweep(root):
    spec = importlib.util.spec_from_file_location("sweep", os.path.join(root, "scripts", "sweep.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run_sweep(root, args, timeout=60, env=None):
    """sweep.py as a program: (exit code, stdout, stderr)."""
    proc = subprocess.run([sys.executable, os.path.join(root, "scripts", "sweep.py"), *args],
                          capture_output=True, text=True, timeout=timeout, env=env)
    return proc.returncode, proc.stdout, proc.stderr


def write_families(folder, families, name="families.json", **top):
    """A families file of `families` (a dict, or raw JSON text), returns its path."""
    path = os.path.join(folder, name)
    with open(path, "w") as f:
        if isinstance(families, str):
            f.write(families)
        else:
            json.dump(dict(top, families=families), f)
    return path


def one_param(spec, key="door.mass", family="fam"):
    return {family: {"example": "door", "params": {key: spec}}}


# The fake example: records its pid, its command line and a grandchild's pid in $FAKE_LOG,
# prints criteria lines as the examples do, writes --output, and sleeps: 0.1 s for the scenes
# named in $FAKE_FAST (comma-separated, or "all"), 60 s for the others. $FAKE_IGNORE_TERM=1 makes
# it ignore SIGTERM.
FAKE_EXAMPLE = r'''#!{python}
import json, os, signal, subprocess, sys, time
argv = sys.argv
out = argv[argv.index("--output") + 1]
scene = os.path.basename(out)[:-len(".csv")]
fast = os.environ.get("FAKE_FAST", "")
slow = not (fast == "all" or scene in fast.split(","))
if os.environ.get("FAKE_IGNORE_TERM") == "1":
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
child = subprocess.Popen(["sleep", "60"]) if slow else None
log = os.environ["FAKE_LOG"]
record = {{"scene": scene, "pid": os.getpid(), "child": child.pid if child else None,
          "argv": argv}}
tmp = os.path.join(log, f".{{scene}}.{{os.getpid()}}.tmp")
with open(tmp, "w") as f:
    json.dump(record, f)
os.rename(tmp, os.path.join(log, f"{{scene}}.{{os.getpid()}}.json"))
with open(out, "w") as f:
    f.write("time\n0\n")
time.sleep(60 if slow else 0.1)
print("  [PASS] door opened: 90 deg at 12.3 s")
print("  [PASS] no unwanted contact: 0 steps")
print(f"{{os.path.basename(argv[0])}}: 12.3 s simulated, 0.1 s wall")
'''


def make_fake_build(folder):
    """A build folder with examples/<name>/amppi_<name> for each example sweep.py runs."""
    build = os.path.join(folder, "build")
    for example in ("door", "valve", "valve_disturbance"):
        os.makedirs(os.path.join(build, "examples", example), exist_ok=True)
        path = os.path.join(build, "examples", example, "amppi_" + example)
        with open(path, "w") as f:
            f.write(FAKE_EXAMPLE.format(python=sys.executable))
        os.chmod(path, 0o755)
    return build


def started(log):
    """The fake examples' records, in the order they started."""
    records = []
    for name in os.listdir(log):
        if name.endswith(".json") and not name.startswith("."):
            path = os.path.join(log, name)
            with open(path) as f:
                records.append((os.stat(path).st_mtime_ns, json.load(f)))
    return [r for _, r in sorted(records, key=lambda x: x[0])]


def alive(pid):
    """Whether `pid` runs (a zombie, which a container's init may leave, does not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            state = f.read().rsplit(")", 1)[1].split()[0]
        return state not in ("Z", "X")
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
