"""Input fuzzer (issue 10): mutate a synthetic campaign and a run file, run every command.

A tiny campaign is made with ``fdlab synth`` (one series, one frequency, 3 levels up
and down: 3 ``.vos`` records, one of them MAT Level 4, and 3 ``.txt`` exports) and
ingested into a run file. Then each case copies them into a fresh temporary folder,
applies one mutation and runs the commands on the mutant in a subprocess
(``[sys.executable, "-m", "fdlab", ...]``, the environment passed through, with this
repository first on ``PYTHONPATH``, 60 s per call). Each call is classified:

``refused``
    non-zero exit, no traceback, a message that names the mutated file (or flag), at
    most a few lines;
``unclear``
    a refusal without a traceback that does not name the file or floods the terminal;
``traceback``
    a ``Traceback`` in the output, or a crash signal (negative return code);
``hang``
    over the time limit (the process group is killed);
``silent_wrong``
    exit 0 but a stated check fails: a non-finite or non-positive F0/E_d/e_d/f_r with
    status ok in ``records.csv``, bare NaN in ``threshold.json``, an input file
    modified, a run file with non-finite samples or impossible rates after ``ingest``,
    ``validate`` calling a broken run file valid, ``simulate --json`` converged with an
    energy mismatch, a mutation that the input contract says must be refused accepted,
    a refused ``ingest`` replacing the previous run file, ...;
``overrefused``
    a control case (a mutation that changes nothing that matters) was refused;
``accepted``
    exit 0 and the outputs pass the checks.

A case's outcome is the worst of its calls. Checks that already fail on the unmutated
baseline are reported once as baseline problems and not counted per case.

    PYTHONPATH=$PWD python scripts/fuzz_inputs.py [--quick] [--cases N] [--seed S]
        [--only mat,txt,...] [--jobs 2] [--report fuzz-report.json] [--findings F.md]
    PYTHONPATH=$PWD python scripts/fuzz_inputs.py --case 'mat:S13_001.vos:SampleRate=nan' --keep /tmp/m

``--case`` replays cases whose name contains the text, keeps the mutant (``--keep``)
and prints the commands to rerun by hand. The exit status is 1 when any traceback,
hang or silent wrong result was found, else 0.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import csv
import hashlib
import io
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter, defaultdict
from dataclasses import asdict, dataclass, field
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

OUTCOMES = ["accepted", "refused", "unclear", "overrefused", "silent_wrong", "traceback", "hang"]
SEVERITY = {o: i for i, o in enumerate(OUTCOMES)}
FAILING = {"traceback", "hang", "silent_wrong"}
FAMILIES = ["control", "mat", "mat2", "txt", "formats", "manifest", "rig", "runfile", "cli",
            "outputs"]
#: share of the cases per family (a family with fewer candidates takes all of them)
WEIGHTS = {"control": 0.02, "mat": 0.14, "mat2": 0.12, "txt": 0.14, "formats": 0.06,
           "manifest": 0.11, "rig": 0.07,
           "runfile": 0.2, "cli": 0.17, "outputs": 0.03}

TINY_SCENE = """\
# fuzz_inputs.py: the smallest campaign synth allows (3 levels up and down, one frequency)
[campaign]
seed = 1
txt_every = 2
mat4_every = 2
[acquisition]
decimation = 100
frame_length = 2048
pretrigger = 128
[sweep]
levels = 3
[[series]]
name = "S"
Fs = 0.7
frequencies_hz = [13]
"""

#: the records of the tiny campaign: S13_001.vos is a version-2 record (struct SLm, MAT
#: Level 5), S13_003.vos version 1 in MAT Level 4, S13_005.vos version 1 in Level 5 (taken
#: from the same scene synthesised with mat_version = 1), the .txt are SigLab text exports
V2, VOS4, VOS5, TXT = "S13_001.vos", "S13_003.vos", "S13_005.vos", "S13_002.txt"
RECORDS = ["S13_001.vos", "S13_002.txt", "S13_003.vos", "S13_004.txt", "S13_005.vos",
           "S13_006.txt"]


@dataclass
class Case:
    """One mutation and the commands to run on it (picklable: the pool runs it)."""

    family: str
    name: str                      # unique, e.g. "mat:S13_001.vos:SampleRate=nan"
    kind: str                      # campaign | runfile | cli | outputs
    mutate: str                    # name of a module-level function
    params: dict = field(default_factory=dict)
    expect: str = "any"            # any | refuse | accept
    names: tuple = ()              # a clear refusal names one of these
    argv: tuple = ()               # cli/outputs: the fdlab commands, '{x}' filled per case
    invalid: bool | None = None    # runfile: must validate call it invalid?
    expected_records: int | None = len(RECORDS)
    same_data: bool = False        # if ingest accepts it, the samples must equal the base's


@dataclass
class Call:
    command: str
    argv: list
    rc: int | None
    seconds: float
    outcome: str
    reason: str
    signature: str
    stderr_tail: str


# ---------------------------------------------------------------------------- running

def fdlab_env() -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    env.setdefault("PYTHONHASHSEED", "0")
    return env


def run_fdlab(argv: list, cwd: Path, timeout: float) -> tuple[int | None, str, str, float]:
    """Run ``python -m fdlab *argv`` in ``cwd``; rc None means it was killed for a hang."""
    started = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "fdlab", *argv], cwd=cwd, env=fdlab_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
        rc = proc.returncode
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        out, err = proc.communicate()
        rc = None
    return rc, out.decode("utf-8", "replace"), err.decode("utf-8", "replace"), \
        time.perf_counter() - started


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def snapshot(root: Path) -> dict[str, str]:
    """Hash of every file under ``root`` (the inputs a command must not change)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file() and not p.is_symlink():
            try:
                out[str(p.relative_to(root))] = sha(p)
            except OSError:
                out[str(p.relative_to(root))] = "unreadable"
    return out


def changed_inputs(before: dict[str, str], root: Path, protected: set[str] | None = None) -> list[str]:
    out = []
    for rel, digest in before.items():
        if protected is not None and rel not in protected:
            continue
        p = root / rel
        if not p.exists():
            out.append(f"{rel} deleted")
        elif p.is_file() and sha(p) != digest:
            out.append(f"{rel} modified")
    return out


_TB_FRAME = re.compile(r'File "([^"]+)", line (\d+), in (\S+)')


def traceback_signature(text: str) -> str:
    """``ExcType: message @ fdlab/module.py:func`` with numbers and paths normalised."""
    idx = text.rfind("Traceback (most recent call last)")
    tail = text[idx:].splitlines()[1:]
    last = next((ln.strip() for ln in tail if ln.strip() and not ln.startswith((" ", "\t"))), "")
    frames = _TB_FRAME.findall(text[idx:])
    where = ""
    for path, _line, func in reversed(frames):
        if "/fdlab/" in path and "/site-packages/" not in path:
            where = path[path.rfind("/fdlab/") + 1:] + ":" + func
            break
    if not where and frames:
        path, _line, func = frames[-1]
        where = Path(path).name + ":" + func
    return f"{normalise(last)} @ {where}"


def normalise(msg: str) -> str:
    msg = re.sub(r"(/[^\s'\"]+)+", lambda m: Path(m.group(0)).name, msg)
    msg = re.sub(r"0x[0-9a-f]+", "0x?", msg)
    msg = re.sub(r"[-+]?\d+(\.\d+)?([eE][-+]?\d+)?", "N", msg)
    return msg[:200]


def classify(case: Case, command: str, argv: list, rc, out: str, err: str, secs: float,
             check) -> Call:
    """One call's outcome; ``check()`` gives the silent-wrong problems of an exit 0."""
    both = out + "\n" + err
    tail = "\n".join(err.strip().splitlines()[-8:])[-1500:]
    if rc is None:
        return Call(command, argv, rc, secs, "hang", f"no result within {secs:.0f} s",
                    f"{command}: hang ({case.family}:{mutation_kind(case.name)})", tail)
    if "Traceback (most recent call last)" in both:
        sig = traceback_signature(both)
        return Call(command, argv, rc, secs, "traceback", sig, f"{command}: {sig}", tail)
    if rc < 0:
        sig = f"killed by signal {-rc}"
        return Call(command, argv, rc, secs, "traceback", sig, f"{command}: {sig}", tail)
    if rc != 0:
        lines = [ln for ln in err.splitlines() if ln.strip()
                 and not ln.startswith(("note:", "warning:"))]
        if case.expect == "accept":
            return Call(command, argv, rc, secs, "overrefused", "control case refused",
                        f"{command}: control refused ({case.name})", tail)
        if not lines:
            return Call(command, argv, rc, secs, "unclear", "non-zero exit, nothing on stderr",
                        f"{command}: silent refusal", tail)
        if len(lines) > 6 or max(len(ln) for ln in lines) > 400:
            return Call(command, argv, rc, secs, "unclear",
                        f"{len(lines)} lines / {max(len(ln) for ln in lines)} chars",
                        f"{command}: flood ({case.family}:{mutation_kind(case.name)})", tail)
        if case.names and not any(n.lower() in err.lower() for n in case.names):
            return Call(command, argv, rc, secs, "unclear",
                        f"message names none of {list(case.names)}",
                        f"{command}: unnamed ({normalise(lines[-1])[:80]})", tail)
        return Call(command, argv, rc, secs, "refused", lines[-1][:200], "", tail)
    problems = check()
    if problems:
        return Call(command, argv, rc, secs, "silent_wrong", "; ".join(problems)[:500],
                    f"{command}: {problems[0].split(':')[0]} ({case.family}:{mutation_kind(case.name)})",
                    tail)
    return Call(command, argv, rc, secs, "accepted", "", "", tail)


def mutation_kind(name: str) -> str:
    """The mutation without its value: 'mat:S13_001.vos:SampleRate=nan' -> 'SampleRate'."""
    last = name.split(":", 2)[-1]
    return re.split(r"[=@]", last)[0]


# ------------------------------------------------------------------- output checks

BASELINE_SUPPRESS: set[str] = set()


def strict_json(text: str):
    def bad(const):
        raise ValueError(f"bare {const}")
    return json.loads(text, parse_constant=bad)


def process_problems(out_dir: Path) -> list[str]:
    """Stated checks on a ``process`` output folder that exited 0."""
    probs = []
    rec = out_dir / "records.csv"
    if not rec.is_file():
        return [f"no-records-csv: {rec.name} missing after exit 0"]
    with open(rec, newline="", encoding="utf-8", errors="replace") as fh:
        rows = list(csv.DictReader(fh))
        for row in rows:
            if row.get("status") != "ok":
                continue
            for col in ("F0_N", "Ed_J", "e_d", "f_r"):
                try:
                    v = float(row.get(col, "nan") or "nan")
                except ValueError:
                    v = math.nan
                if not math.isfinite(v):
                    # f_r is undefined, by design, in a sweep without a visible transition
                    # (Eq. 21 needs F0|threshold; the paper's Fig. 10d): the row then says
                    # so in f_r_scaling = "unscaled" and the report names the sweep. Only
                    # an f_r that is NaN without that reason is a finding
                    if col == "f_r" and row.get("f_r_scaling") == "unscaled":
                        continue
                    cid = "ok-nan-f_r" if col == "f_r" else "ok-nonfinite"
                    probs.append(f"{cid}: {row.get('file')} {col}={row.get(col)!r} with status ok")
                elif col in ("F0_N", "Ed_J") and v <= 0:
                    probs.append(f"ok-nonpositive: {row.get('file')} {col}={v:g} with status ok")
            try:
                spp = float(row.get("samples_per_period") or "nan")
            except ValueError:
                spp = math.nan
            if spp < 8:
                # issue 10 item 6: fewer than about 8 samples per period is no measurement
                probs.append(f"ok-undersampled: {row.get('file')} {spp:g} samples per period "
                             "with status ok")
    tj = out_dir / "threshold.json"
    if tj.is_file():
        try:
            strict_json(tj.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError) as exc:
            probs.append(f"invalid-json: threshold.json {exc}")
    return [p for p in probs if p.split(":")[0] not in BASELINE_SUPPRESS]


def runfile_problems(path: Path, expected_records: int | None) -> list[str]:
    """Stated checks on a run file that ``ingest`` wrote with exit 0."""
    import h5py
    import numpy as np

    probs = []
    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        return [f"unreadable-runfile: {exc}"]
    with f:
        recs = f.get("records")
        if recs is None:
            return ["no-records: run file has no /records"]
        names = list(recs)
        if expected_records is not None and len(names) != expected_records:
            probs.append(f"record-count: {len(names)} records in the run file, "
                         f"{expected_records} listed, exit 0")
        mass = f["campaign"].attrs.get("sledge_mass_kg", math.nan)
        if not (np.isfinite(mass) and mass > 0):
            probs.append(f"bad-mass: sledge_mass_kg={mass!r}")
        for n in names:
            g = recs[n]
            rec = g.attrs.get("record")
            fs = float(rec["sample_rate_hz"]) if rec is not None else math.nan
            ns = int(rec["n_samples"]) if rec is not None else -1
            exc = float(g.attrs.get("excitation_hz", math.nan))
            if not (math.isfinite(fs) and 0 < fs <= 1e7):
                probs.append(f"bad-rate: {n} sample_rate_hz={fs!r}")
            if not (math.isfinite(exc) and 0 < exc < fs / 2):
                probs.append(f"bad-excitation: {n} excitation_hz={exc!r} (sample rate {fs:g})")
            for dn, ds in g.items():
                if not isinstance(ds, h5py.Dataset):
                    continue
                data = ds[()]
                if data.shape != (ns,):
                    probs.append(f"bad-length: {n}/{dn} shape {data.shape}, n_samples {ns}")
                if data.dtype.kind in "fc" and not np.all(np.isfinite(data)):
                    probs.append(f"nonfinite-samples: {n}/{dn} has NaN/Inf samples")
    return [p for p in probs if p.split(":")[0] not in BASELINE_SUPPRESS]


def same_data_problems(path: Path, base_run: Path) -> list[str]:
    """The samples of every record in ``path`` equal those of the unmutated base run file.

    For mutations that change nothing a reader should care about (line ends, a BOM,
    reordered channels, a missing optional variable): accepting them is right, reading
    other numbers from them is a silent wrong result. Tolerance 1e-12 of the channel's
    peak: both sides parse the same digits, so only the last bit may differ.
    """
    import h5py
    import numpy as np

    probs = []
    with h5py.File(path, "r") as new, h5py.File(base_run, "r") as old:
        for name, g in old["records"].items():
            if name not in new["records"]:
                continue
            for ch, ds in g.items():
                ref = ds[()]
                got = new["records"][name].get(ch)
                if got is None:
                    probs.append(f"data-differs: {name}/{ch} missing after a harmless mutation")
                    continue
                got = got[()]
                tol = 1e-12 * float(np.max(np.abs(ref))) if ref.size else 0.0
                if got.shape != ref.shape or not np.allclose(got, ref, rtol=0, atol=tol):
                    d = (float(np.max(np.abs(got - ref))) if got.shape == ref.shape
                         else f"shape {got.shape} vs {ref.shape}")
                    probs.append(f"data-differs: {name}/{ch} differs from the unmutated "
                                 f"campaign ({d}) after a harmless mutation")
    return probs[:4]


def simulate_problems(out: str, argv: list) -> list[str]:
    try:
        res = strict_json(out.strip().splitlines()[-1] if out.strip() else "")
    except (ValueError, IndexError) as exc:
        return [f"invalid-json: simulate --json output: {exc}"]
    probs = []
    if res.get("converged"):
        ed, mm, w_in = res.get("e_d"), res.get("energy_mismatch"), res.get("W_in")
        if not (isinstance(ed, (int, float)) and math.isfinite(ed)):
            probs.append(f"converged-nonfinite: e_d={ed!r} converged")
        if not (isinstance(mm, (int, float)) and math.isfinite(mm)) or abs(mm) > 1e-2:
            # energy balance W_in = E_d + E_damper to 1 % of W_in: a converged periodic
            # solution satisfies it to ~1e-9 (scripts/extreme_cases.py)
            probs.append(f"converged-energy: energy_mismatch={mm!r} (W_in {w_in!r}) converged")
        law = res.get("scene", {}).get("friction", {}).get("law")
        sc = res.get("scene", {})
        fr = res.get("f_r")
        if law == "coulomb" and "k" not in sc and "c" not in sc and isinstance(fr, float) \
                and 0 < fr < 1 and isinstance(ed, float) and math.isfinite(ed):
            # free mass, Coulomb, 0 < f_r < 1: it slips, so 0 < e_d <= 4/pi (paper Eq. 12)
            if not (0 < ed <= 4 / math.pi * (1 + 1e-6)):
                probs.append(f"coulomb-bound: e_d={ed!r} outside (0, 4/pi] at f_r {fr}, converged")
    return probs


def csv_problems(path: Path) -> list[str]:
    if not path.is_file():
        return [f"no-csv: {path.name} missing after exit 0"]
    try:
        text = path.read_text(encoding="utf-8")
        rows = list(csv.reader(io.StringIO(text)))
    except (UnicodeDecodeError, csv.Error) as exc:
        return [f"csv-unreadable: {path.name}: {exc} (overwritten by the PNG?)"]
    probs = []
    if not rows or "e_d" not in ",".join(rows[0]):
        return [f"csv-unreadable: {path.name} has no e_d header"]
    head = rows[0]
    for r in rows[1:]:
        for h, v in zip(head, r, strict=False):
            if h in ("f_r", "e_d"):
                try:
                    x = float(v)
                except ValueError:
                    continue
                if not math.isfinite(x):
                    probs.append(f"csv-nonfinite: {h}={v} in {path.name}")
    return probs[:3]


def synth_problems(folder: Path) -> list[str]:
    import numpy as np
    import scipy.io as sio
    import tomllib

    probs = []
    if not folder.is_dir():
        return [f"synth-no-folder: {folder.name} missing after exit 0"]
    try:
        tomllib.loads((folder / "rig.toml").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        probs.append(f"invalid-rig-toml: synth wrote a rig.toml that does not parse: {exc}")
    for p in sorted(folder.glob("*.vos"))[:3]:
        try:
            d = sio.loadmat(p)
        except Exception as exc:  # noqa: BLE001 - anything unreadable is the finding
            probs.append(f"unreadable-record: {p.name}: {exc}")
            continue
        td = d.get("TimeDat")
        if td is not None and not np.all(np.isfinite(td)):
            probs.append(f"nonfinite-samples: {p.name} TimeDat has NaN/Inf")
    return probs


# ------------------------------------------------------------------------ the cases

def run_case(case: Case, base: dict, timeout: float, keep: str | None = None) -> dict:
    """Copy the base into a fresh folder, mutate it, run the commands, classify."""
    work = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="fuzz-", dir=base["tmp"]))
    work.mkdir(parents=True, exist_ok=True)
    calls: list[Call] = []
    commands_run: list[list] = []
    try:
        shutil.copytree(base["campaign"], work / "campaign", dirs_exist_ok=True)
        shutil.copy2(base["run"], work / "run.h5")
        (work / "scene.toml").write_text(TINY_SCENE, encoding="utf-8")
        globals()[case.mutate](work, **{k: v for k, v in case.params.items() if k != "post"})
        inputs = snapshot(work)

        def call(command, argv, check, protected=None):
            before = inputs if protected is None else {k: v for k, v in snapshot(work).items()
                                                       if k in protected}
            rc, out, err, secs = run_fdlab(argv, work, timeout)
            commands_run.append(argv)

            def full_check():
                probs = changed_inputs(before, work)
                probs = [f"input-modified: {p}" for p in probs]
                return probs + check(out)

            c = classify(case, command, argv, rc, out, err, secs, full_check)
            if c.outcome in ("refused", "unclear", "traceback", "hang"):
                mod = changed_inputs(before, work)
                if mod:
                    c = Call(command, argv, rc, secs, "silent_wrong",
                             "input-modified by a failing command: " + "; ".join(mod)[:300],
                             f"{command}: input-modified on failure ({case.family})",
                             c.stderr_tail)
            calls.append(c)
            return c, out

        if case.kind == "campaign":
            old_run = sha(work / "run.h5")
            (work / "prev").mkdir()
            shutil.move(work / "run.h5", work / "prev" / "run.h5")
            inputs = snapshot(work)

            def ingest_check(_out):
                probs = runfile_problems(work / "run.h5", case.expected_records)
                if case.same_data:
                    probs += same_data_problems(work / "run.h5", Path(base["run"]))
                if case.expect == "refuse":
                    probs.append(f"accepted-invalid: ingest exit 0 on {case.name}")
                return probs

            c, _ = call("ingest", ["ingest", "campaign", "-o", "run.h5", "--no-progress"],
                        ingest_check)
            del old_run
            if c.rc == 0 and (work / "run.h5").is_file():
                call("process", ["process", "run.h5", "-o", "out", "--no-plots", "-q"],
                     lambda _o: process_problems(work / "out"))
        elif case.kind == "runfile":
            def validate_check(_out):
                if case.invalid:
                    return [f"valid-but-broken: validate calls the run file valid after {case.name}"]
                return []

            call("validate", ["validate", "run.h5"], validate_check)
            call("info", ["info", "run.h5"], lambda _o: [])
            plots = case.params.get("plots", False)
            argv = ["process", "run.h5", "-o", "out", "-q"] + ([] if plots else ["--no-plots"])
            call("process", argv, lambda _o: process_problems(work / "out"))
        else:  # cli / outputs: argv templates; checks by the command
            for argv in case.argv:
                argv = list(argv)
                command = argv[0]

                def check(out, argv=argv, command=command):
                    probs = []
                    if case.expect == "refuse":
                        probs.append(f"accepted-invalid: {command} exit 0 on {case.name}")
                    if command == "simulate" and "--json" in argv:
                        probs += simulate_problems(out, argv)
                    if command == "curve":
                        o = argv[argv.index("-o") + 1] if "-o" in argv else "curve.csv"
                        probs += csv_problems(work / Path(o).with_suffix(".csv")
                                              if not o.endswith(".csv") else work / o)
                    if command == "synth":
                        probs += synth_problems(work / argv[argv.index("-o") + 1])
                    if command == "process":
                        o = argv[argv.index("-o") + 1] if "-o" in argv else None
                        if o:
                            probs += process_problems(work / o)
                    return probs + globals()[case.params.get("post", "post_none")](work, argv)

                call(command, argv, check)
    except Exception as exc:  # noqa: BLE001 - a broken mutation is reported, not fatal
        calls.append(Call("fuzzer", [], None, 0.0, "unclear", f"fuzzer error: {exc!r}",
                          f"fuzzer: {type(exc).__name__}", ""))
    finally:
        if not keep:
            shutil.rmtree(work, ignore_errors=True)
    worst = max(calls, key=lambda c: SEVERITY[c.outcome]) if calls else None
    return {"case": asdict(case), "outcome": worst.outcome if worst else "accepted",
            "calls": [asdict(c) for c in calls], "dir": str(work), "commands": commands_run}


def post_none(_work: Path, _argv: list) -> list[str]:
    return []


# ------------------------------------------------------------- mutation functions
# Each takes the case folder (campaign/, run.h5, scene.toml) and its params.

def m_none(work: Path) -> None:
    return None


def _mat_load(path: Path) -> tuple[dict, str]:
    import scipy.io as sio

    fmt = "4" if sio.matlab.matfile_version(path)[0] == 0 else "5"
    d = sio.loadmat(path)
    return {k: v for k, v in d.items() if not k.startswith("__")}, fmt


def _mat_save(path: Path, d: dict, fmt: str) -> None:
    import scipy.io as sio

    sio.savemat(path, d, format=fmt)


def _value(kind: str, like):
    """A replacement value of kind ``kind`` for the numeric array ``like``."""
    import numpy as np
    import scipy.sparse as sp

    try:
        a = np.asarray(like, dtype=float) if like is not None else np.zeros((1, 1))
    except (TypeError, ValueError):  # a text variable (key, labels): a numeric stand-in
        a = np.ones((1, 1))
    table = {
        "nan": lambda: np.full_like(a, np.nan), "inf": lambda: np.full_like(a, np.inf),
        "-inf": lambda: np.full_like(a, -np.inf), "zero": lambda: np.zeros_like(a),
        "neg": lambda: -np.abs(a) - 1, "huge": lambda: np.full_like(a, 1e300),
        "tiny": lambda: np.full_like(a, 1e-300), "1e12": lambda: np.full_like(a, 1e12),
        "half": lambda: a + 0.5,
        "string": lambda: "512", "cell": lambda: _cell(a),
        "sparse": lambda: sp.csc_matrix(a.reshape(a.shape[0], -1) if a.ndim else a.reshape(1, 1)),
        "bool": lambda: a.astype(bool), "complex": lambda: a + 1j,
        "empty": lambda: np.zeros((0, 0)), "transposed": lambda: a.T,
        "wronglen": lambda: a.reshape(-1)[: max(1, a.size // 2)].reshape(-1, 1) if a.size > 1 else np.array([[1.0, 2.0]]),
        "3d": lambda: np.stack([a, a], axis=-1) if a.ndim == 2 else np.zeros((2, 2, 2)),
        "int32": lambda: a.astype(np.int32), "float32": lambda: a.astype(np.float32),
        "struct": lambda: {"a": a},
    }
    return table[kind]()


def _cell(a):
    import numpy as np

    c = np.empty((1, 1), dtype=object)
    c[0, 0] = a
    return c


def m_mat_var(work: Path, file: str, var: str, kind: str) -> None:
    """Replace a whole MAT variable with a value of another kind (type, shape, NaN...)."""
    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    d[var] = _value(kind, d.get(var))
    if fmt == "4" and kind in ("cell", "struct", "bool", "3d"):
        fmt = "5"
    _mat_save(path, d, fmt)


def _targets(work: Path, file: str, ext: str = ".vos") -> list[Path]:
    """``file`` in the campaign, or every record of that extension for ``*``."""
    if file == "*":
        return sorted(p for p in (work / "campaign").iterdir() if p.suffix == ext)
    return [work / "campaign" / file]


def m_mat_elem(work: Path, file: str, var: str, index: tuple, value: float) -> None:
    """Set one element of a numeric MAT variable (e.g. ChanStat[0, 2] = NaN)."""
    import numpy as np

    for path in _targets(work, file):
        d, fmt = _mat_load(path)
        if _is_v2(d) and var == "ChanStat":
            _v2_chanstat(d, index[0], index[1], value)
        else:
            a = np.array(d[var], dtype=float)
            a[tuple(index)] = value
            d[var] = a
        _mat_save(path, d, fmt)


def m_mat_rate(work: Path, file: str, rate: float) -> None:
    """A consistent record at another sample rate: SampleRate and Tvec agree, so only a
    plausibility check (samples per period, Nyquist) can catch it."""
    import numpy as np

    for path in _targets(work, file):
        d, fmt = _mat_load(path)
        if _is_v2(d):
            td = np.asarray(d["SLm"]["tdxvec"][0, 0], dtype=float)
            delay = round(float(td.reshape(-1)[0]) * float(np.asarray(d["SampleRate"]).reshape(-1)[0]))
            d["SampleRate"] = np.array([[rate]])
            d["SLm"]["tdxvec"][0, 0] = ((delay + np.arange(td.size)) / rate).reshape(td.shape)
        else:
            n = np.asarray(d["TimeDat"]).shape[0]
            delay = float(np.asarray(d["TrigDelay"]).reshape(-1)[0])
            d["SampleRate"] = np.array([[rate]])
            d["Tvec"] = ((delay + np.arange(n)) / rate).reshape(-1, 1)
        _mat_save(path, d, fmt)


def m_mat_column(work: Path, file: str, col: int, how: str) -> None:
    """TimeDat column ``col``: all zeros (dead channel), negated, scaled, NaN at one sample."""
    for path in _targets(work, file):
        d, fmt = _mat_load(path)
        if _is_v2(d):
            _v2_column(d, col, how)
            _mat_save(path, d, fmt)
        else:
            _mat_column(path, col, how)


def _mat_column(path: Path, col: int, how: str) -> None:
    import numpy as np

    d, fmt = _mat_load(path)
    a = np.array(d["TimeDat"], dtype=float)
    if how == "zeros":
        a[:, col] = 0.0
    elif how == "negate":
        a[:, col] = -a[:, col]
    elif how == "huge":
        a[:, col] = a[:, col] * 1e300
    elif how == "nan1":
        a[len(a) // 3, col] = np.nan
    elif how == "inf1":
        a[len(a) // 2, col] = np.inf
    elif how == "const":
        a[:, col] = 0.01
    elif how == "few":
        a = a[:40]
        d["Tvec"] = d["Tvec"][:40]
    d["TimeDat"] = a
    _mat_save(path, d, fmt)


def _is_v2(d: dict) -> bool:
    return "SLm" in d


def _drop_field(arr, name: str):
    """A copy of the structured (struct) array ``arr`` without field ``name``."""
    import numpy as np

    names = [n for n in arr.dtype.names if n != name]
    out = np.empty(arr.shape, dtype=[(n, "O") for n in names])
    for n in names:
        out[n] = arr[n]
    return out


def m_slm(work: Path, file: str, field: str, kind: str, chan: int | None = None,
          value=None) -> None:
    """Edit a field of the version-2 struct ``SLm`` or of ``SLm.scmeas(chan)``.

    ``kind``: a :func:`_value` kind (nan, string, sparse, ...), ``literal`` (``value``),
    ``scale`` (times ``value``), ``set1`` (one sample = ``value``), ``delete`` (the field
    removed), ``truncate`` (the struct array cut to ``value`` entries).
    """
    import numpy as np

    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    slm = d["SLm"]
    holder = slm if chan is None else slm["scmeas"][0, 0]
    idx = (0, 0) if chan is None else (0, chan)
    if kind == "delete":
        new = _drop_field(holder, field)
        if chan is None:
            d["SLm"] = new
        else:
            slm["scmeas"][0, 0] = new
    elif kind == "truncate":
        slm["scmeas"][0, 0] = holder[:, : int(value)].copy()
    else:
        old = holder[field][idx]
        if kind == "literal":
            new = np.array(value) if isinstance(value, list) else value
        elif kind == "scale":
            new = np.asarray(old, dtype=float) * value
        elif kind == "shift":
            new = np.asarray(old, dtype=float) + value
        elif kind == "set1":
            new = np.array(old, dtype=float)
            new.reshape(-1)[new.size // 2] = value
        else:
            new = _value(kind, old)
        holder[field][idx] = new
    _mat_save(path, d, fmt)


def _v2_column(d: dict, col: int, how: str) -> None:
    """The :func:`_mat_column` mutation on ``SLm.scmeas(col).tdmeas`` of a version-2 record."""
    import numpy as np

    sc = d["SLm"]["scmeas"][0, 0]
    a = np.array(sc["tdmeas"][0, col], dtype=float)
    flat = a.reshape(-1)
    if how == "zeros":
        flat[:] = 0.0
    elif how == "negate":
        flat[:] = -flat
    elif how == "huge":
        flat[:] = flat * 1e300
    elif how == "nan1":
        flat[flat.size // 3] = np.nan
    elif how == "inf1":
        flat[flat.size // 2] = np.inf
    elif how == "const":
        flat[:] = 0.01
    sc["tdmeas"][0, col] = a


def _v2_chanstat(d: dict, r: int, c: int, v: float) -> None:
    """ChanStat[r, c] = v in a version-2 record, with SLm.scmeas kept consistent with it."""
    import numpy as np

    cs = np.array(d["ChanStat"], dtype=float)
    cs[r, c] = v
    d["ChanStat"] = cs
    sc = d["SLm"]["scmeas"][0, 0]
    if c == 2:
        sc["eu_val"][0, r] = np.array([[v]])
        if "euscale_fac" in sc.dtype.names:
            sc["euscale_fac"][0, r] = np.array([[v]])
    elif c == 4:
        sc["fs_val"][0, r] = np.array([[v]])
    elif c == 3 and v:
        d["SLm"]["ovld"][0, 0] = np.array([[r + 1.0]])


def m_mat_permute(work: Path, file: str, how: str, perm: list) -> None:
    """Reorder channels consistently: TimeDat columns with TimeMap (``cols``), or ChanStat
    rows with ChanLabel and EULabel rows (``rows``). Either way the record is the same."""
    import numpy as np

    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    if how == "cols":
        d["TimeDat"] = np.asarray(d["TimeDat"])[:, perm]
        d["TimeMap"] = np.asarray(d["TimeMap"]).reshape(-1)[perm].reshape(-1, 1)
    else:
        for var in ("ChanStat", "ChanLabel", "EULabel"):
            d[var] = np.asarray(d[var])[perm]
    _mat_save(path, d, fmt)


def m_mat_del(work: Path, file: str, var: str) -> None:
    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    d.pop(var, None)
    _mat_save(path, d, fmt)


def m_mat_set(work: Path, file: str, var: str, value) -> None:
    """Set a variable to a literal (key strings, labels)."""
    import numpy as np

    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    d[var] = np.array(value) if isinstance(value, list) else value
    _mat_save(path, d, fmt)


def m_mat_roundtrip(work: Path, file: str) -> None:
    path = work / "campaign" / file
    d, fmt = _mat_load(path)
    _mat_save(path, d, fmt)


def m_truncate(work: Path, file: str, frac: float) -> None:
    path = work / file
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * frac)])


def m_flip(work: Path, file: str, offsets: list, xor: int) -> None:
    path = work / file
    data = bytearray(path.read_bytes())
    for off in offsets:
        data[int(off * len(data)) % len(data)] ^= xor
    path.write_bytes(bytes(data))


def m_replace_bytes(work: Path, file: str, content: str) -> None:
    """Replace the whole file: empty, text, PNG header, an HDF5 file, random bytes, a folder."""
    path = work / file
    if content == "dir":
        path.unlink()
        path.mkdir()
        return
    blobs = {"empty": b"", "text": b"hello, this is not a record\n",
             "png": b"\x89PNG\r\n\x1a\n" + b"\x00" * 100,
             "random": bytes(random.Random(7).getrandbits(8) for _ in range(4096)),
             "nul": b"\x00" * 4096}
    if content == "hdf5":
        shutil.copy(work / "run.h5", path)
    elif content == "mat":
        shutil.copy(work / "campaign" / VOS5, path)
    else:
        path.write_bytes(blobs[content])


def _lines(path: Path) -> list[str]:
    """The lines of a text export with LF ends (SigLab writes CRLF: see :func:`_write_lines`)."""
    return path.read_bytes().decode("utf-8").replace("\r\n", "\n").splitlines(keepends=True)


def _write_lines(path: Path, ls: list[str], raw: bool = False) -> None:
    """Write ``ls`` back with the file's own line ends (CRLF or LF), or as given (raw)."""
    eol = "\r\n" if b"\r\n" in path.read_bytes() else "\n"
    text = "".join(ls)
    path.write_bytes((text if raw or eol == "\n" else text.replace("\n", eol)).encode("utf-8"))


def m_txt_line(work: Path, file: str, line: int, how: str, value: str = "") -> None:
    """Header line ``line`` removed, duplicated, garbled, or its numbers replaced."""
    path = work / "campaign" / file
    ls = _lines(path)
    if how == "remove":
        del ls[line]
    elif how == "dup":
        ls.insert(line, ls[line])
    elif how == "garble":
        ls[line] = "x#@!% \u00e9\u00e9 \t zz\n"
    elif how == "number":
        ls[line] = re.sub(r"(?<![\w.])\d+(\.\d+)?(?![\w.])", value, ls[line], count=1)
    elif how == "set":
        ls[line] = value + "\n"
    elif how == "allnumbers":
        ls[line] = re.sub(r"\d+(\.\d+)?", value, ls[line])
    _write_lines(path, ls)


def m_txt_body(work: Path, file: str, how: str, row: float = 0.5, value: str = "") -> None:
    """Body mutations: ragged rows, non-numeric cells, NaN, line ends, order."""
    for path in _targets(work, file, ".txt"):
        _txt_body(path, how, row, value)


def _txt_body(path: Path, how: str, row: float, value: str) -> None:
    ls = _lines(path)
    start = next(i for i, ln in enumerate(ls) if ln.startswith("Time(")) + 1
    i = start + int(row * (len(ls) - start - 1))
    cells = ls[i].rstrip("\n").split("\t")
    if how == "cell":
        cells[1 + (i % 4)] = value
        ls[i] = "\t".join(cells) + "\n"
    elif how == "drop_cell":
        del cells[2]
        ls[i] = "\t".join(cells) + "\n"
    elif how == "extra_cell":
        ls[i] = "\t".join(cells + ["1.0"]) + "\n"
    elif how == "no_trailing_tab":
        ls[start:] = [ln.rstrip("\n").rstrip("\t") + "\n" for ln in ls[start:]]
    elif how == "lf":
        pass
    elif how == "mixed":
        ls = [ln.rstrip("\n") + ("\r\n" if k % 2 else "\n") for k, ln in enumerate(ls)]
    elif how == "cr_only":
        ls = [ln.rstrip("\n") + "\r" for ln in ls]
    elif how == "blank_line":
        ls.insert(i, "\n")
    elif how == "swap_rows":
        ls[i], ls[i + 1] = ls[i + 1], ls[i]
    elif how == "dup_row":
        ls.insert(i, ls[i])
    elif how == "drop_rows":
        del ls[i:i + 5]
    elif how == "cut_row":
        ls = ls[:i] + [ls[i][: len(ls[i]) // 2]]
    elif how == "comma":
        ls[i] = ls[i].replace(".", ",")
    elif how == "spaces":
        ls[start:] = [ln.replace("\t", "  ") for ln in ls[start:]]
    elif how == "time_const":
        for k in range(start, len(ls)):
            c = ls[k].split("\t")
            c[0] = "0.00000000"
            ls[k] = "\t".join(c)
    elif how == "zero_force":
        for k in range(start, len(ls)):
            c = ls[k].split("\t")
            c[1] = "0.00000000"
            ls[k] = "\t".join(c)
    elif how == "header_only":
        ls = ls[:start]
    elif how == "one_row":
        ls = ls[:start + 1]
    _write_lines(path, ls, raw=how in ("lf", "mixed", "cr_only"))


def m_txt_encoding(work: Path, file: str, how: str) -> None:
    path = work / "campaign" / file
    text = path.read_bytes().decode("utf-8")
    if how == "latin1_mu":
        path.write_bytes(text.replace("(um)", "(\u00b5m)").encode("latin-1"))
    elif how == "utf8_mu":
        path.write_bytes(text.replace("(um)", "(\u00b5m)").encode("utf-8"))
    elif how == "utf16":
        path.write_bytes(text.encode("utf-16"))
    elif how == "bom":
        path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    elif how == "nul_body":
        k = len(text) * 2 // 3
        path.write_bytes(text[:k].encode() + b"\x00" + text[k:].encode())
    elif how == "nul_header":
        path.write_bytes(text.encode().replace(b"Sampled at", b"Sampled\x00at", 1))
    elif how == "invalid_utf8":
        path.write_bytes(text.encode().replace(b"Force", b"F\xff\xferce", 1))
    elif how == "invalid_utf8_body":
        k = len(text) // 2
        path.write_bytes(text[:k].encode() + b"\xff\xfe" + text[k:].encode())


def m_manifest(work: Path, how: str, col: str = "", value: str = "", row: int = 0) -> None:
    path = work / "campaign" / "manifest.csv"
    text = path.read_bytes().decode("utf-8")
    rows = list(csv.reader(io.StringIO(text)))
    head = rows[0]
    if how == "drop_col":
        j = head.index(col)
        rows = [r[:j] + r[j + 1:] for r in rows]
    elif how == "rename_col":
        rows[0][head.index(col)] = value
    elif how == "cell":
        rows[1 + row][head.index(col)] = value
    elif how == "dup_row":
        rows.insert(1 + row, rows[1 + row])
    elif how == "dup_file":
        rows[2][0] = rows[1][0]
    elif how == "drop_row":
        del rows[1 + row]
    elif how == "header_only":
        rows = rows[:1]
    elif how == "short_row":
        rows[1 + row] = rows[1 + row][:3]
    elif how == "long_row":
        rows[1 + row] = rows[1 + row] + ["extra"]
    elif how == "extra_col":
        rows = [r + (["notes"] if k == 0 else ["x"]) for k, r in enumerate(rows)]
    elif how == "swap_cols":
        rows = [[r[1], r[0]] + r[2:] for r in rows]
    out = io.StringIO()
    csv.writer(out, lineterminator="\n").writerows(rows)
    data = out.getvalue()
    if how == "nul":
        data = text.replace("up", "u\x00p", 1)
    elif how == "crlf":
        data = text.replace("\n", "\r\n")
    elif how == "bom":
        data = "\ufeff" + text
    elif how == "quoted":
        data = "\n".join(",".join(f'"{c}"' for c in ln.split(",")) for ln in text.splitlines()) + "\n"
    elif how == "spaces":
        data = text.replace(",", ", ")
    elif how == "blank_lines":
        data = text.replace("\n", "\n\n", 2)
    elif how == "comment":
        data = "# operator notes\n" + text
    if how == "latin1":
        path.write_bytes(text.replace(",up,", ",up\u00e9,", 1).encode("latin-1"))
    elif how == "utf16":
        path.write_bytes(text.encode("utf-16"))
    elif how == "empty":
        path.write_bytes(b"")
    else:
        path.write_text(data, encoding="utf-8", newline="")
    if how == "unlisted":
        shutil.copy(work / "campaign" / VOS5, work / "campaign" / "S13_099.vos")
    if how == "missing_file":
        (work / "campaign" / RECORDS[3]).unlink()


def m_rig(work: Path, how: str, text: str = "") -> None:
    path = work / "campaign" / "rig.toml"
    base = path.read_text(encoding="utf-8")
    if how == "replace":
        path.write_text(base.replace(text.split("=>")[0], text.split("=>")[1]), encoding="utf-8")
    elif how == "append":
        path.write_text(base + "\n" + text + "\n", encoding="utf-8")
    elif how == "prepend":
        path.write_text(text + "\n" + base, encoding="utf-8")
    elif how == "bytes":
        path.write_bytes(base.encode().replace(b"Force", text.encode("latin-1"), 1))
    elif how == "whole":
        path.write_text(text, encoding="utf-8")
    elif how == "eu_off":
        # force channel with EU off in the records: needs a [sensitivity] from rig.toml
        import numpy as np

        for f in (VOS5,):
            d, fmt = _mat_load(work / "campaign" / f)
            cs = np.array(d["ChanStat"], dtype=float)
            cs[0, 1] = 0
            d["ChanStat"] = cs
            _mat_save(work / "campaign" / f, d, fmt)
        if text:
            path.write_text(base + "\n" + text + "\n", encoding="utf-8")


def m_h5(work: Path, op: str, target: str = "", attr: str = "", field: str = "",
         value=None, plots: bool = False) -> None:
    """Edit run.h5 with h5py: delete, retype, resize, NaN-fill, links."""
    import h5py
    import numpy as np

    with h5py.File(work / "run.h5", "r+") as f:
        if op == "del":
            del f[target]
        elif op == "attr_del":
            del f[target].attrs[attr]
        elif op == "attr_set":
            f[target].attrs[attr] = value
        elif op == "attr_str":
            f[target].attrs[attr] = str(value)
        elif op == "rec_field":
            obj = f[target]
            rec = obj.attrs["record"].copy()
            rec[field] = value
            obj.attrs["record"] = rec
        elif op == "cal_field":
            obj = f[target]
            cal = obj.attrs["calibration"].copy()
            cal[field] = value
            obj.attrs["calibration"] = cal
        elif op in ("ds_fill", "ds_set1", "ds_scale", "ds_retype", "ds_resize", "ds_2d",
                    "ds_string", "ds_negate"):
            data = f[target][()]
            if op == "ds_fill":
                data = np.full_like(data, value)
            elif op == "ds_set1":
                data[len(data) // 2] = value
            elif op == "ds_scale":
                data = data * value
            elif op == "ds_negate":
                data = -data
            elif op == "ds_retype":
                data = data.astype(value)
            elif op == "ds_resize":
                data = data[: int(value)]
            elif op == "ds_2d":
                data = np.stack([data, data], axis=1)
            elif op == "ds_string":
                data = np.array([b"abc"] * 4)
            del f[target]
            f[target] = data
        elif op == "softloop":
            del f[target]
            f[target] = h5py.SoftLink("/" + target)
        elif op == "softdangling":
            del f[target]
            f[target] = h5py.SoftLink("/nowhere/at/all")
        elif op == "hardcycle":
            f[target]["loop"] = f["/records"]
        elif op == "external":
            del f[target]
            f[target] = h5py.ExternalLink("missing.h5", "/data")
        elif op == "group_for_ds":
            del f[target]
            f.create_group(target)
        elif op == "ds_for_group":
            del f[target]
            f[target] = np.zeros(3)
        elif op == "extra_record":
            f.copy(f[target], "records/zz_extra.vos")


# ----------------------------------------------------------- case generators

def gen_control(rng: random.Random) -> list[Case]:
    c = [Case("control", "control:unchanged", "campaign", "m_none", expect="accept"),
         Case("control", "control:runfile-unchanged", "runfile", "m_none", {}, expect="accept",
              invalid=False),
         Case("control", f"control:{VOS5}:roundtrip", "campaign", "m_mat_roundtrip",
              {"file": VOS5}, expect="accept"),
         Case("control", f"control:{VOS4}:roundtrip", "campaign", "m_mat_roundtrip",
              {"file": VOS4}, expect="accept"),
         Case("control", f"control:{V2}:roundtrip", "campaign", "m_mat_roundtrip",
              {"file": V2}, expect="accept")]
    return c


ALL_NUM = {"nan", "inf", "-inf", "zero", "neg", "huge", "tiny", "1e12", "half"}
MAT_SCALARS = {  # variable -> values that the input contract says must be refused
    # SampleRate and TrigDelay must agree with Tvec = (TrigDelay + k) / SampleRate: any
    # change of one alone makes the record contradict itself
    "SampleRate": ALL_NUM,
    "TrigDelay": ALL_NUM,
    "CenterFreq": ALL_NUM - {"zero"},          # non-zero: zoom, complex data
    "OutF1": ALL_NUM - {"nan"},                # when present it must agree with the manifest
    "SystemClk": set(),
    "Navg": set(),
    "vi_timestamp": set(),
    "TimeMap": {"nan", "inf", "huge", "1e12", "neg", "zero", "half", "-inf", "tiny"},
    "Tvec": ALL_NUM,
}
SCALARS = {"SampleRate", "TrigDelay", "CenterFreq", "OutF1", "SystemClk", "Navg"}
NUM_KINDS = ["nan", "inf", "-inf", "zero", "neg", "huge", "tiny", "1e12", "half"]
TYPE_KINDS = ["string", "cell", "sparse", "bool", "complex", "empty", "transposed", "wronglen",
              "3d", "int32", "struct"]
TYPE_REFUSE = {"string", "cell", "complex", "empty", "struct"}


def gen_mat(rng: random.Random) -> list[Case]:
    out = []
    n = f"mat:{VOS5}"
    for var, refuse in MAT_SCALARS.items():
        for kind in NUM_KINDS:
            out.append(Case("mat", f"{n}:{var}={kind}", "campaign", "m_mat_var",
                            {"file": VOS5, "var": var, "kind": kind},
                            expect="refuse" if kind in refuse else "any", names=(VOS5,)))
        for kind in TYPE_KINDS:
            if kind == "transposed" and var in SCALARS:
                continue
            must = kind in TYPE_REFUSE and var in ("SampleRate", "TimeMap", "TrigDelay")
            out.append(Case("mat", f"{n}:{var}={kind}", "campaign", "m_mat_var",
                            {"file": VOS5, "var": var, "kind": kind},
                            expect="refuse" if must else "any", names=(VOS5,)))
    for var in ("ChanStat", "TimeDat", "ChanLabel", "EULabel", "key"):
        for kind in TYPE_KINDS + ["nan", "huge"]:
            if var in ("ChanLabel", "EULabel", "key") and kind in ("nan", "huge", "half"):
                continue
            if var == "key" and kind == "transposed":
                continue
            must = var in ("ChanStat", "TimeDat") and kind in TYPE_REFUSE | {"nan", "wronglen", "3d"}
            must = must or var == "key"
            out.append(Case("mat", f"{n}:{var}={kind}", "campaign", "m_mat_var",
                            {"file": VOS5, "var": var, "kind": kind},
                            expect="refuse" if must else "any", names=(VOS5,)))
    # ChanStat columns: [channel, EU on, EU value, overload, Vrng]
    refuse_col = {0: {math.nan, math.inf, -math.inf, 1e300, -1.0, 0.0, 2.5, 1e12},
                  1: {math.nan, math.inf, 2.5},
                  2: {math.nan, math.inf, -math.inf, 1e300},
                  3: {math.nan, math.inf},
                  4: {math.nan, math.inf}}
    for col in range(5):
        for v in (math.nan, math.inf, -math.inf, 0.0, -1.0, 1e300, 1e-300, 1e12, 2.5):
            for r in (0, 2):
                out.append(Case("mat", f"{n}:ChanStat[{r},{col}]={v:g}", "campaign", "m_mat_elem",
                                {"file": VOS5, "var": "ChanStat", "index": (r, col), "value": v},
                                expect="refuse" if v in refuse_col[col] else "any",
                                names=(VOS5,)))
    for j, v in ((0, math.nan), (1, 13.0), (1, math.inf), (2, 99.0), (3, 1e300), (5, -1.0),
                 (0, 1e12), (4, math.nan)):
        out.append(Case("mat", f"{n}:vi_timestamp[0,{j}]={v:g}", "campaign", "m_mat_elem",
                        {"file": VOS5, "var": "vi_timestamp", "index": (0, j), "value": v},
                        names=(VOS5,)))
    for r, v in ((0, 99.0), (1, 1.0), (3, math.nan), (2, 1e300), (0, 0.0)):
        out.append(Case("mat", f"{n}:TimeMap[{r},0]={v:g}", "campaign", "m_mat_elem",
                        {"file": VOS5, "var": "TimeMap", "index": (r, 0), "value": v},
                        expect="refuse", names=(VOS5,)))
    for col in range(4):
        for how in ("zeros", "negate", "huge", "nan1", "inf1", "const", "few"):
            out.append(Case("mat", f"{n}:TimeDat[:,{col}]={how}", "campaign", "m_mat_column",
                            {"file": VOS5, "col": col, "how": how},
                            expect="refuse" if how in ("nan1", "inf1") else "any",
                            names=(VOS5,)))
    # the whole sweep at once (every .vos): a dead or inverted channel everywhere, an
    # absurd EU value everywhere, a consistent but far too low sample rate
    for col, how in ((0, "zeros"), (0, "negate"), (1, "zeros"), (2, "zeros"), (2, "negate"),
                     (0, "huge"), (0, "const"), (2, "const")):
        out.append(Case("mat", f"mat:*.vos:TimeDat[:,{col}]={how}", "campaign", "m_mat_column",
                        {"file": "*", "col": col, "how": how}, names=(".vos",)))
    for r, c, v in ((0, 2, -88.968), (0, 2, 0.0), (0, 2, 1e308), (2, 2, -25.0), (1, 2, 0.0),
                    (0, 2, 1e-300), (0, 4, 1e-9), (0, 4, 0.0), (0, 3, 1.0)):
        out.append(Case("mat", f"mat:*.vos:ChanStat[{r},{c}]={v:g}", "campaign", "m_mat_elem",
                        {"file": "*", "var": "ChanStat", "index": (r, c), "value": v},
                        names=(".vos",)))
    for rate in (51.2, 25.6, 12.8, 51200.0, 128000.0):
        for f in (VOS5, "*"):
            out.append(Case("mat", f"mat:{f if f != '*' else '*.vos'}:consistent_rate={rate:g}", "campaign", "m_mat_rate",
                            {"file": f, "rate": rate}, names=(".vos",)))
    for how, perm in (("cols", [1, 0, 2, 3]), ("cols", [3, 2, 1, 0]), ("rows", [3, 2, 1, 0]),
                      ("rows", [0, 2, 1, 3])):
        for f in (VOS5, VOS4):
            out.append(Case("mat", f"mat:{f}:permute={how}:{perm}", "campaign", "m_mat_permute",
                            {"file": f, "how": how, "perm": perm}, names=(f,)))
    must_have = {"key", "SampleRate", "ChanStat", "ChanLabel", "TimeMap", "TimeDat"}
    for var in ("key", "SampleRate", "ChanStat", "ChanLabel", "EULabel", "TrigDelay", "TimeMap",
                "TimeDat", "Tvec", "vi_timestamp", "OutF1", "OutFunction", "SystemClk",
                "CenterFreq", "Navg"):
        for f in (VOS5, VOS4):
            out.append(Case("mat", f"mat:{f}:missing={var}", "campaign", "m_mat_del",
                            {"file": f, "var": var},
                            expect="refuse" if var in must_have else "any", names=(f,)))
    for val, exp in (("DSPt vna_1 file", "any"), ("hello", "refuse"), ("", "refuse"),
                     ("DSPt vos_1 file", "any"), ("DSPt vos_9 file", "refuse")):
        out.append(Case("mat", f"{n}:key='{val}'", "campaign", "m_mat_set",
                        {"file": VOS5, "var": "key", "value": val}, expect=exp, names=(VOS5,)))
    for lab, exp in ((["Forc\u00e9~", "Accel~", "LDV vel~", "LDV disp~"], "refuse"),
                     (["Force~", "Force~", "LDV vel~", "LDV disp~"], "refuse"),
                     (["~~~~", "Accel~", "LDV vel~", "LDV disp~"], "refuse"),
                     (["Force", "Accel", "LDV vel", "LDV disp"], "any"),
                     (["Force~", "Accel~", "LDV vel~"], "refuse")):
        out.append(Case("mat", f"{n}:ChanLabel={'|'.join(lab)}", "campaign", "m_mat_set",
                        {"file": VOS5, "var": "ChanLabel", "value": lab}, expect=exp,
                        names=(VOS5,)))
    for f in (VOS5, VOS4):
        for var, kind in (("SampleRate", "nan"), ("TrigDelay", "nan"), ("ChanStat", "sparse"),
                          ("TimeMap", "sparse"), ("SampleRate", "neg"), ("TimeDat", "transposed"),
                          ("TrigDelay", "huge"), ("vi_timestamp", "string")):
            if f == VOS5:
                continue
            out.append(Case("mat", f"mat:{f}:{var}={kind}", "campaign", "m_mat_var",
                            {"file": f, "var": var, "kind": kind},
                            expect="refuse" if var in MAT_SCALARS and kind in MAT_SCALARS[var]
                            else "any", names=(f,)))
        for _ in range(8):
            frac = rng.choice([0.0, 0.001, 0.01, 0.05]) if rng.random() < 0.3 else rng.random()
            out.append(Case("mat", f"mat:{f}:truncate@{frac:.4f}", "campaign", "m_truncate",
                            {"file": f"campaign/{f}", "frac": frac}, expect="refuse",
                            names=(f,)))
        for _ in range(8):
            offs = [rng.random() for _ in range(rng.choice([1, 4, 32]))]
            xor = rng.choice([1, 0x80, 0xFF])
            out.append(Case("mat", f"mat:{f}:flip@{offs[0]:.4f}x{len(offs)}^{xor}", "campaign",
                            "m_flip", {"file": f"campaign/{f}", "offsets": offs, "xor": xor},
                            names=(f,)))
        for content in ("empty", "text", "png", "hdf5", "random", "nul", "dir"):
            out.append(Case("mat", f"mat:{f}:whole={content}", "campaign", "m_replace_bytes",
                            {"file": f"campaign/{f}", "content": content}, expect="refuse",
                            names=(f,)))
    return out


def gen_mat_v2(rng: random.Random) -> list[Case]:
    """Version-2 records (struct SLm): its fields, and the flat variables beside it."""
    out = []
    n, nm = f"mat2:{V2}", (V2,)

    def add(name, exp="any", mutate="m_slm", **p):
        if mutate == "m_slm":
            p["file"] = V2
        out.append(Case("mat2", f"{n}:{name}", "campaign", mutate, p, expect=exp, names=nm))

    for kind in ("nan", "string", "empty", "sparse", "cell", "complex", "huge", "3d"):
        add(f"SLm.clist={kind}", "any" if kind == "sparse" else "refuse", field="clist", kind=kind)
    for lit, exp in (([1, 2, 3], "any"), ([1, 2, 3, 4, 5], "refuse"), ([1, 1, 3, 4], "refuse"),
                     ([0, 1, 2, 3], "refuse"), ([4, 3, 2, 1], "any"), ([1, 2, 3, 4.5], "refuse"),
                     ([1, 2, 3, 17], "refuse"), ([-1, 2, 3, 4], "refuse")):
        add(f"SLm.clist={lit}", exp, field="clist", kind="literal", value=lit)
    for kind in ("nan", "string", "empty", "complex", "wronglen", "3d", "inf", "zero"):
        add(f"SLm.tdxvec={kind}", "refuse", field="tdxvec", kind=kind)
    add("SLm.tdxvec=set1:nan", "refuse", field="tdxvec", kind="set1", value=math.nan)
    add("SLm.tdxvec=scale:2", "refuse", field="tdxvec", kind="scale", value=2.0)
    add("SLm.tdxvec=shift:half-sample", "any", field="tdxvec", kind="shift", value=0.5 / 512)
    add("SLm.tdxvec=shift:1e6s", "any", field="tdxvec", kind="shift", value=1e6)
    for ch in (0, 2):
        f = f"SLm.scmeas({ch + 1})"
        for kind, exp in (("nan", "refuse"), ("empty", "refuse"), ("string", "refuse"),
                          ("complex", "refuse"), ("wronglen", "refuse"), ("3d", "refuse"),
                          ("sparse", "any"), ("int32", "any"), ("bool", "any"), ("zero", "any"),
                          ("huge", "any"), ("cell", "refuse"), ("struct", "refuse")):
            add(f"{f}.tdmeas={kind}", exp, field="tdmeas", kind=kind, chan=ch)
        add(f"{f}.tdmeas=set1:nan", "refuse", field="tdmeas", kind="set1", value=math.nan, chan=ch)
        add(f"{f}.tdmeas=set1:inf", "refuse", field="tdmeas", kind="set1", value=math.inf, chan=ch)
        add(f"{f}.tdmeas=scale:1e300", "any", field="tdmeas", kind="scale", value=1e300, chan=ch)
        add(f"{f}.tdmeas=scale:-1", "any", field="tdmeas", kind="scale", value=-1.0, chan=ch)
        for kind in ("nan", "inf", "string", "empty", "complex"):
            add(f"{f}.eu_val={kind}", "refuse", field="eu_val", kind=kind, chan=ch)
        for v in (0.0, -1.0, 2.0, 1e300):
            add(f"{f}.eu_val=scale:{v:g}", "refuse", field="eu_val", kind="scale", value=v, chan=ch)
        add(f"{f}.euscale_fac=scale:2", "refuse", field="euscale_fac", kind="scale", value=2.0,
            chan=ch)
        add(f"{f}.euscale_fac=nan", "refuse", field="euscale_fac", kind="nan", chan=ch)
        add(f"{f}.euscale_fac=1", "refuse", field="euscale_fac", kind="literal", value=1.0, chan=ch)
        add(f"{f}.euscale_fac=delete", "any", field="euscale_fac", kind="delete", chan=ch)
        for v, exp in ((0.0, "refuse"), (2.0, "refuse"), (math.nan, "refuse"), ("on", "refuse")):
            add(f"{f}.eu_on_off={v}", exp, field="eu_on_off", kind="literal", value=v, chan=ch)
        for v, exp in (("Forse", "refuse"), ("", "refuse"), (5.0, "refuse"), ("Force ", "any")):
            if ch == 2 and v == "Force ":
                v = "LDV vel "
            add(f"{f}.label={v!r}", exp, field="label", kind="literal", value=v, chan=ch)
        for kind in ("nan", "zero", "neg", "string"):
            add(f"{f}.fs_val={kind}", "any", field="fs_val", kind=kind, chan=ch)
        add(f"{f}.eu_string='furlong'", "any", field="eu_string", kind="literal", value="furlong",
            chan=ch)
        for fld in ("tdmeas", "eu_val", "label", "eu_on_off"):
            add(f"{f}.delete={fld}", "refuse" if fld == "tdmeas" else "any", field=fld,
                kind="delete", chan=ch)
    for v, exp in (([1.0], "any"), ([99.0], "any"), (math.nan, "any"), ("yes", "any"),
                   ([1.0, 2.0, 3.0, 4.0], "any")):
        add(f"SLm.ovld={v!r}", exp, field="ovld", kind="literal", value=v)
    for v in (1000.0, math.nan, 1e-300, "x", -5.0):
        add(f"SLm.zoomcf={v!r}", "refuse", field="zoomcf", kind="literal", value=v)
    add("SLm.navg=nan", "any", field="navg", kind="nan")
    for fld in ("clist", "tdxvec", "scmeas", "ovld", "zoomcf", "navg"):
        add(f"SLm.delete={fld}", "refuse" if fld in ("clist", "tdxvec", "scmeas") else "any",
            field=fld, kind="delete")
    add("SLm.scmeas=truncate:3", "refuse", field="scmeas", kind="truncate", value=3)
    add("SLm.scmeas=truncate:0", "refuse", field="scmeas", kind="truncate", value=0)
    # the flat variables of a version-2 file must agree with SLm
    add("missing=SLm", "refuse", mutate="m_mat_del", file=V2, var="SLm")
    for kind in ("string", "cell", "empty", "nan"):
        add(f"SLm={kind}", "refuse", mutate="m_mat_var", file=V2, var="SLm", kind=kind)
    add("key='DSPt vos_1 file'", "refuse", mutate="m_mat_set", file=V2, var="key",
        value="DSPt vos_1 file")
    add("key='DSPt vna_2 file'", "any", mutate="m_mat_set", file=V2, var="key",
        value="DSPt vna_2 file")
    for kind in ("nan", "neg", "half", "zero", "string", "huge"):
        add(f"SampleRate={kind}", "refuse", mutate="m_mat_var", file=V2, var="SampleRate",
            kind=kind)
    for kind in ("nan", "half", "huge"):
        add(f"CenterFreq={kind}", "refuse", mutate="m_mat_var", file=V2, var="CenterFreq",
            kind=kind)
    for (r, c), v in (((0, 2), 2 * 88.968), ((0, 1), 0.0), ((0, 2), math.nan), ((0, 0), 9.0),
                      ((2, 2), -25.0)):
        add(f"ChanStat[{r},{c}]={v:g}", "refuse", mutate="m_mat_elem", file=V2, var="ChanStat",
            index=(r, c), value=v)
    add("ChanLabel=Forse", "refuse", mutate="m_mat_set", file=V2, var="ChanLabel",
        value=["Forse~", "Accel~", "LDV vel~", "LDV disp~"])
    for var in ("ChanStat", "ChanLabel", "SampleRate", "key", "EULabel", "vi_timestamp"):
        add(f"missing={var}", "refuse" if var in ("SampleRate", "key") else "any",
            mutate="m_mat_del", file=V2, var=var)
    for _ in range(6):
        frac = rng.random()
        add(f"truncate@{frac:.4f}", "refuse", mutate="m_truncate", file=f"campaign/{V2}",
            frac=frac)
    for _ in range(6):
        offs = [rng.random() for _ in range(rng.choice([1, 4, 32]))]
        add(f"flip@{offs[0]:.4f}x{len(offs)}", "any", mutate="m_flip", file=f"campaign/{V2}",
            offsets=offs, xor=rng.choice([1, 0x80, 0xFF]))
    return out


TXT_HEADER = {0: "banner", 2: "setup", 6: "eu", 3: "channels", 4: "points", 5: "rate", 7: "overload", 8: "averages",
              9: "zoom", 11: "columns"}
TXT_VALUES = ["NaN", "1.2.3", "0", "-1", "1e300", "inf", "", "99999999999999999999", "4.5",
              "513", "1024", "2047"]


def gen_txt(rng: random.Random) -> list[Case]:
    out = []
    n = f"txt:{TXT}"
    for line, what in TXT_HEADER.items():
        for how in ("remove", "dup", "garble"):
            exp = "refuse" if what in ("rate", "points", "columns") and how == "garble" else "any"
            out.append(Case("txt", f"{n}:line{line}({what})={how}", "campaign", "m_txt_line",
                            {"file": TXT, "line": line, "how": how}, expect=exp, names=(TXT,)))
        if what in ("columns", "setup", "eu", "overload"):
            continue
        for v in TXT_VALUES:
            exp = "any"
            if what == "rate":
                exp = "refuse"      # header rate must agree with the time column (0.5 Hz)
            if what == "points" and v not in ():
                exp = "refuse"      # the header length must agree with the body
            if what == "zoom" and v not in ("0", ""):
                exp = "refuse"
            out.append(Case("txt", f"{n}:line{line}({what})={v or 'empty'}", "campaign",
                            "m_txt_line", {"file": TXT, "line": line, "how": "number", "value": v},
                            expect=exp, names=(TXT,)))
    for line, text in ((7, "Had Overloads on \x02 channels: (1 2)"), (7, "Overload status not implemented"),
                       (7, "Channels overloaded: 2"), (7, "Channels overloaded: abc"),
                       (7, "Had Overloads on ? channels: (99)"), (3, "Acquired data on 4 channels ( 1,2,4 )"),
                       (3, "Acquired data on 4 channels ( 1,2,3,4,5 )"), (3, "Acquired data on 4 channels ( )"),
                       (3, "Acquired data on 4 channels ( 1,2,3,nan )"), (11, "Time(sec)\tForce (N)\tAccel (g)\t"),
                       (11, "Time(sec)\tForce (furlong)\tAccel (g)\tLDV vel (mm/s)\tLDV disp (um)\t"),
                       (11, "Time(sec)\tForce (N)\tForce (N)\tLDV vel (mm/s)\tLDV disp (um)\t")):
        exp = "refuse" if "99" in text or "1,2,4 " in text or "( )" in text or "nan" in text \
            or "furlong" in text or "Force (N)\tForce" in text or text.endswith("(g)\t") else "any"
        out.append(Case("txt", f"{n}:line{line}:set={text!r}", "campaign", "m_txt_line",
                        {"file": TXT, "line": line, "how": "set", "value": text}, expect=exp,
                        names=(TXT,)))
    for how, exp in (("cell", "refuse"), ("drop_cell", "refuse"), ("extra_cell", "refuse"),
                     ("no_trailing_tab", "accept"), ("lf", "accept"), ("mixed", "any"),
                     ("cr_only", "any"), ("blank_line", "any"), ("swap_rows", "any"),
                     ("dup_row", "refuse"), ("drop_rows", "refuse"), ("cut_row", "refuse"),
                     ("comma", "refuse"), ("spaces", "any"), ("time_const", "refuse"),
                     ("zero_force", "any"), ("header_only", "refuse"), ("one_row", "refuse")):
        vals = ["abc", "nan", "NaN", "inf", "-inf", "1e400", "", "0x10", "1,5", "--1"] \
            if how == "cell" else [""]
        for v in vals:
            for row in ((0.0, 0.5, 1.0) if how in ("cell", "drop_cell") else (0.5,)):
                e = exp
                if e == "accept":
                    e = "any"   # not controls: they are refused
                out.append(Case("txt", f"{n}:body:{how}{'=' + v if v else ''}@{row}", "campaign",
                                "m_txt_body", {"file": TXT, "how": how, "row": row, "value": v},
                                expect=e, names=(TXT,)))
    for how in ("zero_force", "time_const", "spaces", "no_trailing_tab"):
        out.append(Case("txt", f"txt:*.txt:body:{how}", "campaign", "m_txt_body",
                        {"file": "*", "how": how}, names=(".txt",),
                        expect="refuse" if how == "time_const" else "any"))
    for how, exp in (("latin1_mu", "any"), ("utf8_mu", "any"), ("utf16", "any"), ("bom", "any"),
                     ("nul_body", "refuse"), ("nul_header", "any"), ("invalid_utf8", "any"),
                     ("invalid_utf8_body", "refuse")):
        out.append(Case("txt", f"{n}:encoding={how}", "campaign", "m_txt_encoding",
                        {"file": TXT, "how": how}, expect=exp, names=(TXT,)))
    for _ in range(10):
        frac = rng.random() * (0.05 if rng.random() < 0.4 else 1.0)
        out.append(Case("txt", f"{n}:truncate@{frac:.4f}", "campaign", "m_truncate",
                        {"file": f"campaign/{TXT}", "frac": frac}, expect="refuse", names=(TXT,)))
    for _ in range(6):
        offs = [rng.random() for _ in range(rng.choice([1, 8]))]
        out.append(Case("txt", f"{n}:flip@{offs[0]:.4f}x{len(offs)}", "campaign", "m_flip",
                        {"file": f"campaign/{TXT}", "offsets": offs, "xor": rng.choice([1, 0x40, 0xFF])},
                        names=(TXT,)))
    for content in ("empty", "png", "random", "nul", "mat", "dir"):
        out.append(Case("txt", f"{n}:whole={content}", "campaign", "m_replace_bytes",
                        {"file": f"campaign/{TXT}", "content": content}, expect="refuse",
                        names=(TXT,)))
    return out


# ---- issue 15: the same record as CSV, TDMS or UFF58 (written with the csv module, npTDMS
# and pyuff), under the text record's name (the format is sniffed from the content), then
# a fault in it

def _source_channels(path: Path):
    """(fs, t0, [(label, unit, values in that unit)]) of the text record ``path``."""
    from fdlab.io import read_record

    rec = read_record(path)
    chans = [(c.label, c.source_unit, c.data / c.scale_to_si) for c in rec.channels]
    return rec.sample_rate, rec.t0, chans


def _write_csv(path: Path, fs, t0, chans, fault: str) -> None:
    import csv as _csv
    import io as _io

    n = chans[0][2].size
    header = ["Time (s)"] + [f"{lab} ({unit})" for lab, unit, _ in chans]
    rows = [[repr(t0 + k / fs)] + [repr(float(v[k])) for _, _, v in chans] for k in range(n)]
    if fault == "no_unit":
        header[1] = chans[0][0]
    elif fault == "unknown_unit":
        header[1] = f"{chans[0][0]} (furlong)"
    elif fault == "dup_label":
        header[2] = header[1]
    elif fault == "nan":
        rows[n // 2][1] = "nan"
    elif fault == "text":
        rows[n // 2][2] = "abc"
    elif fault == "ragged":
        rows[n // 3].append("1.0")
    elif fault == "short_row":
        rows[n // 3] = rows[n // 3][:-1]
    elif fault == "skip_sample":
        del rows[n // 2]
    elif fault == "header_only":
        rows = []
    buf = _io.StringIO()
    w = _csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    text = buf.getvalue()
    if fault == "truncate":
        text = text[: len(text) // 2]
    path.write_text(text, encoding="utf-8")


def _write_tdms(path: Path, fs, t0, chans, fault: str) -> None:
    from nptdms import ChannelObject, TdmsWriter

    objs = []
    for i, (lab, unit, v) in enumerate(chans):
        props = {"wf_increment": 1.0 / fs, "wf_start_offset": t0, "unit_string": unit}
        if i == 1 and fault == "no_unit":
            del props["unit_string"]
        if i == 1 and fault == "no_increment":
            del props["wf_increment"]
        if i == 1 and fault == "other_rate":
            props["wf_increment"] = 2.0 / fs
        data = v[:-5] if i == 1 and fault == "short_channel" else v
        objs.append(ChannelObject("rig", lab, data, properties=props))
    with TdmsWriter(str(path)) as w:
        w.write_segment(objs)
    if fault.startswith("truncate"):
        raw = path.read_bytes()
        path.write_bytes(raw[: int(len(raw) * float(fault.split("@")[1]))])


def _write_uff(path: Path, fs, t0, chans, fault: str) -> None:
    import numpy as np
    import pyuff

    specs = {"force": 13, "acceleration": 12, "velocity": 11, "displacement": 8}
    from fdlab.units import lookup_unit

    sets = []
    for i, (lab, unit, v) in enumerate(chans):
        q = (lookup_unit(unit) or ("", 1.0))[0]
        d = dict(func_type=1, rsp_node=i + 1, rsp_dir=3, ref_node=0, ref_dir=0, id1=lab,
                 data=v, x=t0 + np.arange(v.size) / fs, abscissa_spacing=1,
                 abscissa_spec_data_type=17, abscissa_axis_units_lab="s",
                 ordinate_spec_data_type=specs.get(q, 0), ordinate_axis_units_lab=unit,
                 orddenom_spec_data_type=0, orddenom_axis_units_lab="",
                 z_axis_spec_data_type=0, z_axis_axis_units_lab="", num_pts=v.size,
                 load_case_id=1, binary=0)
        if i == 1 and fault == "same_node":
            d["rsp_node"] = 1
        if i == 1 and fault == "frf":
            d["func_type"] = 4
        if i == 1 and fault == "no_unit":
            d["ordinate_axis_units_lab"] = ""
        if i == 1 and fault == "wrong_type":
            d["ordinate_spec_data_type"] = 8 if q != "displacement" else 13
        sets.append(pyuff.prepare_58(**d))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    if fault.startswith("truncate"):
        raw = path.read_bytes()
        path.write_bytes(raw[: int(len(raw) * float(fault.split("@")[1]))])


def m_other_format(work: Path, file: str, fmt: str, fault: str = "") -> None:
    """Replace ``file`` by the same record in ``fmt`` (csv, tdms, uff), with ``fault``."""
    path = work / "campaign" / file
    fs, t0, chans = _source_channels(path)
    {"csv": _write_csv, "tdms": _write_tdms, "uff": _write_uff}[fmt](path, fs, t0, chans, fault)


FORMAT_FAULTS = {
    "csv": ["no_unit", "unknown_unit", "dup_label", "nan", "text", "ragged", "short_row",
            "skip_sample", "header_only", "truncate"],
    "tdms": ["no_unit", "no_increment", "other_rate", "short_channel", "truncate@0.5",
             "truncate@0.9", "truncate@0.999"],
    "uff": ["same_node", "frf", "no_unit", "wrong_type", "truncate@0.3", "truncate@0.8",
            "truncate@0.999"],
}


def gen_formats(rng: random.Random) -> list[Case]:
    out = []
    for fmt, faults in FORMAT_FAULTS.items():
        # the record in another format, no fault: read as it is (CSV: the same numbers;
        # TDMS: the same doubles; UFF58 writes 12 digits and the increment with 6)
        out.append(Case("formats", f"formats:{TXT}:as={fmt}", "campaign", "m_other_format",
                        {"file": TXT, "fmt": fmt}, expect="accept", names=(TXT,),
                        same_data=fmt in ("csv", "tdms")))
        for fault in faults:
            out.append(Case("formats", f"formats:{TXT}:as={fmt}:{fault}", "campaign",
                            "m_other_format", {"file": TXT, "fmt": fmt, "fault": fault},
                            expect="refuse", names=(TXT,)))
    return out


MANIFEST_COLS = ["file", "series", "excitation_hz", "drive_v", "direction", "sequence"]


def gen_manifest(rng: random.Random) -> list[Case]:
    out = []
    nm = ("manifest.csv",)
    for col in MANIFEST_COLS:
        out.append(Case("manifest", f"manifest:drop_col={col}", "campaign", "m_manifest",
                        {"how": "drop_col", "col": col}, expect="refuse", names=nm))
        out.append(Case("manifest", f"manifest:rename_col={col}", "campaign", "m_manifest",
                        {"how": "rename_col", "col": col, "value": col[:-1] + col[-1] * 2},
                        expect="refuse", names=nm))
    cells = {
        "excitation_hz": ["nan", "inf", "0", "-13", "1e20", "1e300", "1e-300", "abc", "", "300",
                          "14", "13.0000001", "0x0d"],
        "drive_v": ["nan", "inf", "-0.1", "1e300", "abc", "", "0"],
        "direction": ["sideways", "", "UP", "up ", "Down"],
        "sequence": ["nan", "1.5", "-1", "1e30", "abc", "", "99999999999999999999", "0", "3"],
        "series": ["", "a b", "S/../x", "\u00e9", "T"],
        "file": ["../x.vos", "/etc/passwd", "nonexistent.vos", "", "S13_001.VOS", "./S13_001.vos",
                 "campaign/S13_001.vos", "S13_001"],
    }
    accept_ok = {("direction", "UP"), ("direction", "up "), ("direction", "Down"),
                 ("series", "T"), ("sequence", "0"), ("file", "./S13_001.vos"),
                 ("excitation_hz", "13.0000001"), ("drive_v", "0"), ("sequence", "3"),
                 ("series", "\u00e9"), ("excitation_hz", "0x0d"), ("series", "a b"),
                 ("series", "S/../x"), ("drive_v", "-0.1")}
    for col, vals in cells.items():
        for v in vals:
            for row in (0, 1):
                if row == 1 and col == "file":
                    continue
                exp = "any" if (col, v) in accept_ok else "refuse"
                if col == "excitation_hz" and v == "14" and row == 1:
                    exp = "any"     # a .txt record has no OutF1 to disagree with
                out.append(Case("manifest", f"manifest:row{row}.{col}={v!r}", "campaign",
                                "m_manifest", {"how": "cell", "col": col, "value": v, "row": row},
                                expect=exp, names=nm + (RECORDS[row],)))
    for how, exp in (("dup_row", "refuse"), ("dup_file", "refuse"), ("drop_row", "refuse"),
                     ("header_only", "refuse"), ("short_row", "refuse"), ("long_row", "refuse"),
                     ("extra_col", "any"), ("swap_cols", "any"), ("nul", "refuse"),
                     ("crlf", "any"), ("bom", "any"), ("quoted", "any"), ("spaces", "any"),
                     ("blank_lines", "any"), ("comment", "any"), ("latin1", "refuse"),
                     ("utf16", "any"), ("empty", "refuse"), ("unlisted", "any"),
                     ("missing_file", "refuse")):
        out.append(Case("manifest", f"manifest:{how}", "campaign", "m_manifest", {"how": how},
                        expect=exp, names=nm + ("S13_099.vos", RECORDS[3]),
                        expected_records=len(RECORDS) if exp == "any" else None))
    for content in ("empty", "png", "random", "nul", "dir"):
        out.append(Case("manifest", f"manifest:whole={content}", "campaign", "m_replace_bytes",
                        {"file": "campaign/manifest.csv", "content": content}, expect="refuse",
                        names=nm))
    out.append(Case("manifest", "manifest:truncate@0.5", "campaign", "m_truncate",
                    {"file": "campaign/manifest.csv", "frac": 0.5}, expect="refuse", names=nm,
                    expected_records=None))
    return out


def gen_rig(rng: random.Random) -> list[Case]:
    out = []
    nm = ("rig.toml",)
    for v in ("nan", "inf", "-inf", "0", "-1", "1e300", "1e-300", '"abc"', "true", "[1.32]",
              "{ value = 1 }", "1e-12", "99999999999999999999"):
        out.append(Case("rig", f"rig:sledge_mass_kg={v}", "campaign", "m_rig",
                        {"how": "replace", "text": f"sledge_mass_kg = 1.32=>sledge_mass_kg = {v}"},
                        expect="refuse", names=nm))
    reps = [
        ("sledge_mass_kg = 1.32=>sledge_mas_kg = 1.32", "refuse"),
        ("sledge_mass_kg = 1.32=>", "refuse"),
        ("[rig]=>[rigg]", "refuse"),
        ("[channels]=>[chanels]", "refuse"),
        ('force = "Force"=>force = "Forse"', "refuse"),
        ('force = "Force"=>force = "Accel"', "refuse"),
        ('force = "Force"=>', "refuse"),
        ('force = "Force"=>force = 1', "refuse"),
        ('force = "Force"=>force = ""', "refuse"),
        ('force = "Force"=>force = "Force~"', "any"),
        ('velocity = "LDV vel"=>velocity = "ldv vel"', "any"),
        ('displacement = "LDV disp"=>', "any"),
        ('displacement = "LDV disp"=>displacement = "LDV disp"\nstrain = "Accel"', "refuse"),
        ('[rig]=>[rig]\n[rig]', "refuse"),
        ('force = "Force"=>force = "Force"\nforce = "Force"', "refuse"),
        ('force = "Force"=>force = "Force', "refuse"),
        ("sledge_mass_kg = 1.32=>sledge_mass_kg = 1.32\nsledge_mass_kg = 2", "refuse"),
    ]
    for rep, exp in reps:
        out.append(Case("rig", f"rig:replace={rep!r}", "campaign", "m_rig",
                        {"how": "replace", "text": rep}, expect=exp, names=nm))
    for txt, exp in (('sensitivity = "abc"', "refuse"), ("[sensitivity]\nforce = 1.0", "any"),
                     ('[sensitivity]\nforce = { value = "abc", unit = "N" }', "refuse"),
                     ('[sensitivity]\nforce = { value = nan, unit = "N" }', "refuse"),
                     ('[sensitivity]\nacceleration = { value = 0, unit = "m/s^2" }', "refuse"),
                     ('[sensitivity]\nacceleration = { value = 9.8, unit = "furlong" }', "refuse"),
                     ("[extra]\nx = 1", "refuse"), ("unknown_top = 1", "refuse")):
        out.append(Case("rig", f"rig:append={txt!r}", "campaign", "m_rig",
                        {"how": "prepend" if not txt.startswith("[") else "append", "text": txt},
                        expect=exp, names=nm))
    for txt in ("", '[sensitivity]\nforce = { value = 88.968, unit = "N" }',
                '[sensitivity]\nforce = { value = nan, unit = "N" }',
                '[sensitivity]\nforce = { value = -88.968, unit = "N" }',
                '[sensitivity]\nforce = { value = 0.0, unit = "N" }',
                '[sensitivity]\nforce = { value = 1e300, unit = "N" }',
                '[sensitivity]\nforce = { value = 88.968, unit = "furlong" }',
                '[sensitivity]\nforce = { value = 88.968 }'):
        exp = "any" if "88.968, unit = \"N\"" in txt or "-88" in txt else "refuse"  # TimeDat stays volts
        out.append(Case("rig", f"rig:eu_off+{txt!r}", "campaign", "m_rig",
                        {"how": "eu_off", "text": txt}, expect=exp, names=nm + (VOS5,)))
    out.append(Case("rig", "rig:bytes=latin1", "campaign", "m_rig",
                    {"how": "bytes", "text": "Forc\u00e9"}, expect="refuse", names=nm))
    out.append(Case("rig", "rig:bytes=nul", "campaign", "m_rig",
                    {"how": "bytes", "text": "For\x00ce"}, expect="refuse", names=nm))
    for content in ("empty", "png", "random", "nul", "dir"):
        out.append(Case("rig", f"rig:whole={content}", "campaign", "m_replace_bytes",
                        {"file": "campaign/rig.toml", "content": content}, expect="refuse",
                        names=nm))
    out.append(Case("rig", "rig:whole=bom", "campaign", "m_rig",
                    {"how": "whole", "text": "\ufeff[rig]\nsledge_mass_kg = 1.32\n[channels]\n"
                     'force = "Force"\nacceleration = "Accel"\nvelocity = "LDV vel"\n'
                     'displacement = "LDV disp"\n'},
                    names=nm))
    return out


def gen_runfile(rng: random.Random) -> list[Case]:
    out = []
    r1 = f"records/{VOS5}"
    rt = f"records/{TXT}"

    def add(name, invalid=True, **p):
        out.append(Case("runfile", f"runfile:{name}", "runfile", "m_h5", p, invalid=invalid,
                        names=("run.h5",), expected_records=None))

    for v in (math.nan, math.inf, 0.0, -1.0, 1e-300, 1e300, 1e-3 / 2, 1e8):
        add(f"{VOS5}.sample_rate_hz={v:g}", op="rec_field", target=r1, field="sample_rate_hz",
            value=v)
    for v in (0, -1, 10**12, 2**62, 2047, 2049):
        add(f"{VOS5}.n_samples={v}", op="rec_field", target=r1, field="n_samples", value=v)
    for v in (10**15, -(10**15), 0):
        add(f"{VOS5}.trig_delay_samples={v}", invalid=None if v == 0 else True, op="rec_field",
            target=r1, field="trig_delay_samples", value=v)
    for v in (math.nan, math.inf, 1e300):
        add(f"{VOS5}.t0_s={v:g}", op="rec_field", target=r1, field="t0_s", value=v)
    for fld, v in (("flagged", 2), ("overload", -1), ("manifest_index", 99),
                   ("manifest_index", -5), ("out_f1_hz", math.inf), ("out_f1_hz", 14.0)):
        add(f"{VOS5}.{fld}={v}", invalid=None, op="rec_field", target=r1, field=fld, value=v)
    for v in (math.nan, math.inf, 0.0, -13.0, 1e20, 1e-300, 300.0, 256.0):
        add(f"{VOS5}.excitation_hz={v:g}", invalid=None if v in (300.0, 256.0) else True,
            op="attr_set", target=r1, attr="excitation_hz", value=v)
    add(f"{VOS5}.excitation_hz='abc'", op="attr_set", target=r1, attr="excitation_hz", value="abc")
    add(f"{TXT}.excitation_hz=1e20", op="attr_set", target=rt, attr="excitation_hz", value=1e20)
    for attr, v in (("drive_v", math.nan), ("drive_v", "abc"), ("direction", "sideways"),
                    ("series", 5), ("sequence", math.nan), ("sequence", "x"),
                    ("source_file", 7), ("source_sha256", "zz")):
        add(f"{VOS5}.{attr}={v!r}", invalid=None if attr == "source_sha256" else True,
            op="attr_set", target=r1, attr=attr, value=v)
    for attr in ("excitation_hz", "record", "direction", "series", "drive_v", "sequence",
                 "source_file"):
        add(f"{VOS5}.del_attr={attr}", op="attr_del", target=r1, attr=attr)
    add(f"{VOS5}.record=1.0", op="attr_set", target=r1, attr="record", value=1.0)
    for v in (math.nan, 0.0, -1.32, math.inf, 1e-300, 1e300):
        add(f"campaign.sledge_mass_kg={v:g}", op="attr_set", target="campaign",
            attr="sledge_mass_kg", value=v)
    add("campaign.sledge_mass_kg='abc'", op="attr_set", target="campaign", attr="sledge_mass_kg",
        value="abc")
    for attr in ("sledge_mass_kg", "role_force", "role_velocity", "n_records", "manifest_csv",
                 "rig_toml", "source_folder", "strict"):
        add(f"campaign.del_attr={attr}", op="attr_del", target="campaign", attr=attr)
    for attr, v in (("role_force", "Nope"), ("role_force", 3), ("n_records", 99),
                    ("n_records", -1), ("n_records", 1e12), ("strict", "yes")):
        add(f"campaign.{attr}={v!r}", invalid=None if v == "Nope" else True, op="attr_set",
            target="campaign", attr=attr, value=v)
    for attr in ("format", "format_version", "created_utc", "fdlab_version"):
        add(f"root.del_attr={attr}", op="attr_del", target="/", attr=attr)
    for attr, v in (("format_version", "9.9"), ("format_version", 2), ("format", "hdf5"),
                    ("created_utc", "yesterday")):
        add(f"root.{attr}={v!r}", op="attr_set", target="/", attr=attr, value=v)
    for tgt in (f"{r1}/force", f"{r1}/velocity", f"{r1}/acceleration", r1, "records",
                "campaign", "campaign/refused"):
        add(f"del={tgt}", invalid=tgt != f"{r1}/displacement", op="del", target=tgt)
    for ch in ("force", "velocity", "acceleration"):
        t = f"{r1}/{ch}"
        add(f"{ch}.fill=nan", op="ds_fill", target=t, value=math.nan)
        add(f"{ch}.set1=nan", op="ds_set1", target=t, value=math.nan)
        add(f"{ch}.set1=inf", op="ds_set1", target=t, value=math.inf)
        add(f"{ch}.fill=0", invalid=None, op="ds_fill", target=t, value=0.0)
        add(f"{ch}.scale=1e300", invalid=None, op="ds_scale", target=t, value=1e300)
        add(f"{ch}.scale=1e-300", invalid=None, op="ds_scale", target=t, value=1e-300)
        add(f"{ch}.negate", invalid=None, op="ds_negate", target=t)
        add(f"{ch}.resize=100", op="ds_resize", target=t, value=100)
        add(f"{ch}.resize=0", op="ds_resize", target=t, value=0)
        add(f"{ch}.2d", op="ds_2d", target=t)
        add(f"{ch}.retype=int32", invalid=None, op="ds_retype", target=t, value="int32")
        add(f"{ch}.retype=float16", invalid=None, op="ds_retype", target=t, value="float16")
        add(f"{ch}.retype=complex", op="ds_retype", target=t, value="complex128")
        add(f"{ch}.string", op="ds_string", target=t)
        add(f"{ch}.group", op="group_for_ds", target=t)
        add(f"{ch}.del_attr=calibration", op="attr_del", target=t, attr="calibration")
        add(f"{ch}.del_attr=unit", op="attr_del", target=t, attr="unit")
        add(f"{ch}.unit=furlong", op="attr_set", target=t, attr="unit", value="furlong")
    for fld, v in (("scale_to_si", math.nan), ("scale_to_si", 0.0), ("vrng_v", -1.0),
                   ("channel_number", -7), ("eu_value", math.inf)):
        add(f"force.calibration.{fld}={v:g}", invalid=None, op="cal_field", target=f"{r1}/force",
            field=fld, value=v)
    add("force.softloop", op="softloop", target=f"{r1}/force")
    add("record.softloop", op="softloop", target=r1)
    add("records.softloop", op="softloop", target="records")
    add("force.dangling", op="softdangling", target=f"{r1}/force")
    add("force.external", op="external", target=f"{r1}/force")
    add("record.hardcycle", op="hardcycle", target=r1)
    add("records.as_dataset", op="ds_for_group", target="records")
    add("record.as_dataset", op="ds_for_group", target=r1)
    add("extra_record", invalid=True, op="extra_record", target=r1)
    for plots in (True,):
        out.append(Case("runfile", "runfile:plots:unchanged", "runfile", "m_none", {},
                        invalid=False, names=("run.h5",), expect="accept",
                        expected_records=None))
        out[-1].params = {"plots": plots}
        out[-1].mutate = "m_plots_none"
        out.append(Case("runfile", "runfile:plots:force.fill=0", "runfile", "m_h5",
                        {"op": "ds_fill", "target": f"{r1}/force", "value": 0.0, "plots": True},
                        invalid=None, names=("run.h5",), expected_records=None))
        out.append(Case("runfile", "runfile:plots:force.set1=nan", "runfile", "m_h5",
                        {"op": "ds_set1", "target": f"{r1}/force", "value": math.nan,
                         "plots": True}, invalid=True, names=("run.h5",), expected_records=None))
    for _ in range(8):
        frac = rng.random()
        out.append(Case("runfile", f"runfile:truncate@{frac:.4f}", "runfile", "m_truncate",
                        {"file": "run.h5", "frac": frac}, invalid=True, names=("run.h5",),
                        expected_records=None))
    for _ in range(8):
        offs = [rng.random() * rng.choice([0.01, 1.0]) for _ in range(rng.choice([1, 8, 64]))]
        out.append(Case("runfile", f"runfile:flip@{offs[0]:.4f}x{len(offs)}", "runfile", "m_flip",
                        {"file": "run.h5", "offsets": offs, "xor": rng.choice([1, 0x80, 0xFF])},
                        invalid=None, names=("run.h5",), expected_records=None))
    for content in ("empty", "text", "png", "random", "mat", "dir"):
        out.append(Case("runfile", f"runfile:whole={content}", "runfile", "m_replace_bytes",
                        {"file": "run.h5", "content": content}, invalid=True,
                        names=("run.h5",), expected_records=None))
    return out


def m_plots_none(work: Path, plots: bool = True) -> None:
    return None


def m_write(work: Path, files: dict) -> None:
    """Write the given files (relative path -> text or bytes) into the case folder."""
    for rel, content in files.items():
        p = work / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, str) and content.startswith("@copy:"):
            src = work / content[6:]
            if src.is_dir():
                shutil.copytree(src, p, dirs_exist_ok=True)
            else:
                shutil.copy2(src, p)
        elif isinstance(content, bytes):
            p.write_bytes(content)
        else:
            p.write_text(content, encoding="utf-8")


def m_scene(work: Path, replace: str = "", append: str = "", whole: str | None = None,
            raw: bytes | None = None) -> None:
    """A mutated tiny synth scene as scene.toml."""
    p = work / "scene.toml"
    if raw is not None:
        p.write_bytes(raw)
        return
    if whole is not None:
        p.write_text(whole, encoding="utf-8")
        return
    text = TINY_SCENE
    if replace:
        old, new = replace.split("=>")
        assert old in text, old
        text = text.replace(old, new)
    p.write_text(text + ("\n" + append + "\n" if append else ""), encoding="utf-8")


SIM_FLAGS = {  # flag -> (law, values that must be refused)
    "m": ("coulomb", {"nan", "inf", "-inf", "0", "-1", "abc", "1e300", "1e-300"}),
    "k": ("coulomb", {"nan", "inf", "-inf", "-1", "abc"}),
    "c": ("coulomb", {"nan", "inf", "-inf", "-1", "abc"}),
    "F0": ("coulomb", {"nan", "inf", "-inf", "0", "abc"}),
    "w0": ("coulomb", {"nan", "inf", "-inf", "0", "-1", "abc"}),
    "fr": ("coulomb", {"nan", "inf", "-inf", "-1", "abc"}),
    "gamma": ("coulomb", {"nan", "inf", "-inf", "-1", "abc", "1e300"}),
    "rtol": ("coulomb", {"nan", "inf", "-inf", "0", "-1", "abc", "1e300"}),
    "eta": ("viscous", {"nan", "inf", "-inf", "0", "-1", "abc"}),
    "d": ("viscous", {"nan", "inf", "-inf", "abc"}),
    "eps": ("arctan", {"nan", "inf", "-inf", "0", "-1", "abc"}),
    "alpha": ("switch", {"nan", "inf", "-inf", "abc"}),
    "vs": ("stribeck", {"nan", "inf", "-inf", "0", "-1", "abc"}),
    "delta": ("stribeck", {"nan", "inf", "-inf", "abc"}),
    "sigma0": ("lugre", {"nan", "inf", "-inf", "0", "-1", "abc"}),
    "sigma1": ("lugre", {"nan", "inf", "-inf", "abc"}),
}
SIM_VALUES = ["nan", "inf", "-inf", "0", "-1", "1e300", "1e-300", "1e-30", "1e12", "abc"]

SYNTH_MUT = [  # (replace 'old=>new' or append text, must refuse)
    ("levels = 3=>levels = 1000000000", True), ("levels = 3=>levels = 0", True),
    ("levels = 3=>levels = -1", True), ("levels = 3=>levels = 2.5", True),
    ('levels = 3=>levels = "abc"', True), ("levels = 3=>levels = nan", True),
    ("frame_length = 2048=>frame_length = 0", True),
    ("frame_length = 2048=>frame_length = 1000000000", True),
    ("frame_length = 2048=>frame_length = 63", True),
    ("frame_length = 2048=>frame_length = nan", True),
    ("decimation = 100=>decimation = 0", True), ("decimation = 100=>decimation = 3", True),
    ("decimation = 100=>decimation = 1e300", True), ("decimation = 100=>decimation = -100", True),
    ("pretrigger = 128=>pretrigger = -5", True), ("pretrigger = 128=>pretrigger = 1e12", True),
    ("Fs = 0.7=>Fs = nan", True), ("Fs = 0.7=>Fs = 0", True), ("Fs = 0.7=>Fs = -0.7", True),
    ("Fs = 0.7=>Fs = 1e300", True), ("Fs = 0.7=>Fs = inf", True),
    ("frequencies_hz = [13]=>frequencies_hz = []", True),
    ("frequencies_hz = [13]=>frequencies_hz = [nan]", True),
    ("frequencies_hz = [13]=>frequencies_hz = [1e20]", True),
    ("frequencies_hz = [13]=>frequencies_hz = [0]", True),
    ('frequencies_hz = [13]=>frequencies_hz = ["a"]', True),
    ("frequencies_hz = [13]=>frequencies_hz = 13", True),
    ("frequencies_hz = [13]=>frequencies_hz = [300]", True),
    ('name = "S"=>name = "a b"', True), ('name = "S"=>name = ""', True),
    ("seed = 1=>seed = -1", True), ("seed = 1=>seed = 1e300", True),
    ("txt_every = 2=>txt_every = -1", True), ("mat4_every = 2=>mat4_every = 1e300", True),
    ("[acquisition]=>[acquisiton]", True), ("[sweep]=>[sweeep]", True),
    ("levels = 3=>levels = 3\nlevel = 4", True),
    ("[[series]]=>[series]", True),
]
SYNTH_APPEND = [
    ("[campaign]\nrecord_interval_s = 1e300", True), ("[campaign]\nrecord_interval_s = nan", True),
    ("[rig]\ngain_damping = 0", None), ("[rig]\ngain_damping = -1", True),
    ("[rig]\nsledge_mass_kg = 0", True), ("[rig]\nsledge_mass_kg = nan", True),
    ("[rig]\nspring_n_per_m = -1e300", True),
    ('[channels.force]\nlabel = "Kraft \u00e9\u00fc"', None),
    ('[channels.force]\nlabel = "For\\"ce"', None),
    ('[channels.force]\nlabel = ""', True), ('[channels.force]\nlabel = "Accel"', True),
    ('[channels.force]\nlabel = "a very long label beyond twenty chars"', None),
    ('[channels.force]\nlabel = "Fo~rce"', None),
    ("[channels.force]\nsensitivity = 0", True), ("[channels.force]\nsensitivity = nan", True),
    ("[channels.force]\nsensitivity = -88", None),
    ("[channels.force]\nvrng = 0", True), ("[channels.force]\nnoise = 1e300", True),
    ("[channels.force]\nnoise = -1", True), ('[channels.force]\nunit = "furlong"', True),
    ("[channels.force]\neu_on = false", None),
    ("[channels.velocity]\nhum = 1e300", True),
    ("[channels.bogus]\nlabel = \"x\"", True),
    ('[friction]\nlaw = "bogus"', True), ("[friction]\nlaw = 3", True),
    ('[friction]\nlaw = "viscous"\neta = 1e-15', None),
    ('[friction]\nlaw = "lugre"\nsigma0 = 1e12', None),
    ("[acquisition]\nsystem_clock_hz = nan", True),
    ("[acquisition]\nmains_hz = -50", True),
    ("[sweep]\nfr_high = 0.2", True), ("[sweep]\nfr_low = nan", True),
    ("[sweep]\nresolution_v = 0", True), ("[sweep]\nresolution_v = 1e300", True),
    ("unknown_top_key = 1", True),
]


def gen_cli(rng: random.Random) -> list[Case]:
    out = []
    for flag, (law, refuse) in SIM_FLAGS.items():
        for v in SIM_VALUES:
            argv = ["simulate", "--law", law, f"--{flag}", v, "--json"]
            out.append(Case("cli", f"cli:simulate --law {law} --{flag} {v}", "cli", "m_none",
                            argv=(tuple(argv),), expect="refuse" if v in refuse else "any",
                            names=(f"--{flag}", f"{flag} =", f"{flag}=", f" {flag} must"),
                            expected_records=None))
    for start in ("1e300,1e300", "nan,0", "0,inf", "1,2,3", "abc", "", "1e-300,-1e-300"):
        out.append(Case("cli", f"cli:simulate --start {start!r}", "cli", "m_none",
                        argv=(("simulate", "--start", start, "--json"),),
                        expect="refuse" if start not in ("1e-300,-1e-300",) else "any",
                        names=("--start", "start"), expected_records=None))
    for fr in ("0.1:0.9:5000000", "0.1:0.9:0", "0.1:0.9:-1", "nan:0.9:3", "0.9:0.1:3", "0.1:0.9",
               "a:b:c", "0.1:0.9:2.5", "-1:2:3", "0.1:0.9:1e300", "0.1:inf:3", "", "0.5:0.5:1",
               "0.1:0.9:3:4"):
        exp = "any" if fr in ("0.9:0.1:3", "0.5:0.5:1") else "refuse"
        out.append(Case("cli", f"cli:curve --fr {fr!r}", "cli", "m_none",
                        argv=(("curve", "--fr", fr, "-o", "c.csv", "--no-progress"),), expect=exp,
                        names=("--fr", "fr"), expected_records=None))
    for flag, v in (("k", "1e-30"), ("m", "1e-300"), ("w0", "1e300"), ("F0", "1e-300"),
                    ("eta", "1e-15")):
        law = SIM_FLAGS[flag][0]
        out.append(Case("cli", f"cli:curve --law {law} --{flag} {v}", "cli", "m_none",
                        argv=(("curve", "--law", law, f"--{flag}", v, "--fr", "0.2:0.8:3", "-o",
                               "c.csv", "--no-progress"),), names=(f"--{flag}", f"{flag} =", f"{flag}="),
                        expected_records=None))
    for rep, must in SYNTH_MUT:
        out.append(Case("cli", f"cli:synth {rep!r}", "cli", "m_scene", {"replace": rep},
                        argv=(("synth", "scene.toml", "-o", "syn", "--no-progress"),),
                        expect="refuse" if must else "any", names=("scene.toml",),
                        expected_records=None))
    for app, must in SYNTH_APPEND:
        out.append(Case("cli", f"cli:synth +{app!r}", "cli", "m_scene", {"append": app},
                        argv=(("synth", "scene.toml", "-o", "syn", "--no-progress"),),
                        expect="refuse" if must else "any", names=("scene.toml",),
                        expected_records=None))
    for what, raw in (("empty", b""), ("csv", b"a,b,c\n1,2,3\n"), ("binary", bytes(range(256))),
                      ("nul", b"[campaign]\nseed = 1\x00\n"), ("latin1", "# \u00e9\n".encode("latin-1") + TINY_SCENE.encode())):
        out.append(Case("cli", f"cli:synth scene={what}", "cli", "m_scene", {"raw": raw},
                        argv=(("synth", "scene.toml", "-o", "syn", "--no-progress"),),
                        expect="refuse", names=("scene.toml",), expected_records=None))
    sim_scenes = [
        ("[scene]\nm = 1\n[excitaton]\nF0 = 1\nw0 = 1\n[friction]\nlaw = \"coulomb\"\nFs = 0.5\n", True),
        ("[scene]\nm = 1\nk = \"abc\"\n[friction]\nFs = 0.5\n", True),
        ("[scene]\nm = 1\nkk = 2\n[friction]\nFs = 0.5\n", True),
        ("[scene]\nm = nan\n[friction]\nFs = 0.5\n", True),
        ("[scene]\nm = 1\n[friction]\nlaw = \"coulomb\"\nFs = 0.5\nFd = 0.6\n", None),
        ("[scene]\nm = 1\n[friction]\nFs = -0.5\n", True),
        ("[scene]\nm = 1\n[friction]\nFs = 0.5\n[excitation]\nf_hz = 1e20\n", True),
        ("[scene]\nm = 1\n[friction]\nFs = 0.5\n[excitation]\nF0 = 1\nw0 = 1\nf_hz = 1\n", True),
        ("a,b,c\n1,2,3\n", True), ("", None),
        ("[scene]\nm = 1\n[friction]\nlaw = \"lugre\"\nFs = 0.5\nsigma0 = 1e12\n", None),
        ("[scene]\nm = 1\n[friction]\nlaw = \"viscous\"\nFs = 0.5\neta = 1e-15\n", None),
    ]
    for text, must in sim_scenes:
        out.append(Case("cli", f"cli:simulate --scene {text[:60]!r}", "cli", "m_scene",
                        {"whole": text}, argv=(("simulate", "--scene", "scene.toml", "--json"),),
                        expect="refuse" if must else "any", names=("scene.toml",),
                        expected_records=None))
    for v, must in (("0", True), ("-1", True), ("abc", True), ("1000000", None), ("1", None),
                    ("1e3", True), ("99999999999999999999", True)):
        out.append(Case("cli", f"cli:process --periods-per-block {v}", "cli", "m_none",
                        argv=(("process", "run.h5", "-o", "out", "--no-plots", "-q",
                               "--periods-per-block", v),), expect="refuse" if must else "any",
                        names=("--periods-per-block", "periods"), expected_records=None))
    for argv, nm in ((("validate", "campaign"), "campaign"), (("info", "campaign"), "campaign"),
                     (("validate", "nothere.h5"), "nothere"), (("info", "nothere.h5"), "nothere"),
                     (("process", "campaign/rig.toml", "-o", "out", "-q"), "rig.toml"),
                     (("process", "nothere.h5", "-o", "out", "-q"), "nothere"),
                     (("report", "campaign"), "campaign"), (("report", "nothere"), "nothere"),
                     (("ingest", "nothere", "-o", "x.h5"), "nothere"),
                     (("ingest", "run.h5", "-o", "x.h5"), "run.h5"),
                     (("synth", "nothere.toml", "-o", "syn"), "nothere"),
                     (("simulate", "--scene", "nothere.toml"), "nothere"),
                     (("simulate", "--scene", "run.h5"), "run.h5")):
        out.append(Case("cli", f"cli:{' '.join(argv)}", "cli", "m_none", argv=(argv,),
                        expect="refuse", names=(nm,), expected_records=None))
    for argv in (("simulate", "--law", "viscous", "--eta", "1e-15", "--json"),
                 ("curve", "--law", "lugre", "--sigma0", "1e12", "--fr", "0.2:0.8:2", "-o",
                  "c.csv", "--no-progress"),
                 ("curve", "--law", "viscous", "--eta", "1e-15", "--fr", "0.2:0.8:2", "-o",
                  "c.csv", "--no-progress")):
        out.append(Case("cli", f"cli:{' '.join(argv[:5])}", "cli", "m_none", argv=(argv,),
                        names=("--eta", "--sigma0", "stiff"), expected_records=None))
    # `fdlab report` on a mutated process output folder
    for what in ("nonutf8", "truncated", "missing", "nan", "empty", "array"):
        out.append(Case("cli", f"cli:report threshold.json={what}", "cli", "m_report_dir",
                        {"what": what}, argv=(("report", "out"), ("report", "out", "--markdown")),
                        expect="refuse" if what != "nan" else "any",
                        names=("threshold.json", "out"), expected_records=None))
    return out


def m_report_dir(work: Path, what: str) -> None:
    """A real process output folder (from the base) with threshold.json mutated."""
    shutil.copytree(BASE_OUT[0], work / "out")
    tj = work / "out" / "threshold.json"
    text = tj.read_text(encoding="utf-8")
    if what == "nonutf8":
        tj.write_bytes(text.encode().replace(b'"S"', b'"S\xff\xfe"'))
    elif what == "truncated":
        tj.write_text(text[: len(text) // 2], encoding="utf-8")
    elif what == "missing":
        tj.unlink()
    elif what == "nan":
        tj.write_text(text.replace('"n_ok": 6', '"n_ok": NaN'), encoding="utf-8")
    elif what == "empty":
        tj.write_text("", encoding="utf-8")
    elif what == "array":
        tj.write_text("[1, 2, 3]", encoding="utf-8")


BASE_OUT: list = []


def gen_outputs(rng: random.Random) -> list[Case]:
    """Issue 10 items 1-5: outputs over inputs, data loss, campaign folders, modes."""
    out = [
        Case("outputs", "outputs:process D/results.h5 -o D", "outputs", "m_write",
             {"files": {"D/results.h5": "@copy:run.h5"}},
             argv=(("process", "D/results.h5", "-o", "D", "--no-plots", "-q"),),
             expect="refuse", names=("results.h5", "D"), expected_records=None),
        Case("outputs", "outputs:process P.h5 (campaign folder P)", "outputs", "m_write",
             argv=(("process", "P.h5", "--no-plots", "-q"),),
             params={"files": {"P": "@copy:campaign", "P.h5": "@copy:run.h5"},
                     "post": "post_campaign_untouched"},
             expected_records=None),
        Case("outputs", "outputs:process run.h5 -o campaign", "outputs", "m_none",
             argv=(("process", "run.h5", "-o", "campaign", "--no-plots", "-q"),),
             expect="refuse", names=("campaign",), expected_records=None),
        Case("outputs", "outputs:ingest campaign -o campaign/run.h5", "outputs", "m_none",
             argv=(("ingest", "campaign", "-o", "campaign/run.h5", "--no-progress"),),
             expect="refuse", names=("campaign",), expected_records=None),
        Case("outputs", "outputs:ingest with a missing file over a good run.h5", "outputs",
             "m_manifest", {"how": "missing_file", "post": "post_none"},
             argv=(("ingest", "campaign", "-o", "run.h5", "--no-progress"),),
             expect="refuse", names=(RECORDS[3],), expected_records=None),
        Case("outputs", "outputs:demo -o D over user files", "outputs", "m_write",
             {"files": {"D/campaign/my_notes.txt": "precious\n", "D/run.h5": "@copy:run.h5"}},
             argv=(("demo", "-o", "D", "--scene", "scene.toml", "-q"),),
             expect="refuse", names=("D",), expected_records=None),
        Case("outputs", "outputs:synth --overwrite over a folder synth did not write", "outputs",
             "m_write", {"files": {"X/my_thesis.tex": "precious\n"}},
             argv=(("synth", "scene.toml", "-o", "X", "--overwrite", "--no-progress"),),
             expect="refuse", names=("X",), expected_records=None),
        Case("outputs", "outputs:curve -o c.png", "outputs", "m_none",
             argv=(("curve", "--fr", "0.3:0.5:2", "-o", "c.png", "--no-progress"),),
             params={"post": "post_curve_png"}, expected_records=None),
        Case("outputs", "outputs:modes of run.h5 and process outputs (umask 022)", "outputs",
             "m_none",
             argv=(("ingest", "campaign", "-o", "new.h5", "--no-progress"),
                   ("process", "new.h5", "-o", "o2", "-q")),
             params={"post": "post_modes"}, expected_records=None),
        Case("outputs", "outputs:process twice, second run leaves no stale/tmp files", "outputs",
             "m_none",
             argv=(("process", "run.h5", "-o", "o3", "-q"),
                   ("process", "run.h5", "-o", "o3", "--no-plots", "-q")),
             params={"post": "post_no_stale"}, expected_records=None),
    ]
    # the ingest-over-good-run.h5 case protects run.h5: it must be the same file afterwards
    out[4].params["post"] = "post_none"
    return out


def post_campaign_untouched(work: Path, _argv: list) -> list[str]:
    before = set(p.name for p in (work / "campaign").iterdir())
    now = set(p.name for p in (work / "P").iterdir())
    new = sorted(now - before)
    return [f"wrote-into-campaign: process wrote {new} into the campaign folder P"] if new else []


def post_curve_png(work: Path, _argv: list) -> list[str]:
    png = work / "c.png"
    if png.is_file() and png.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n":
        return ["curve-png: c.png is not a PNG"]
    csvs = [p for p in work.iterdir() if p.is_file() and p.suffix == ".csv"]
    if not csvs:
        return ["curve-csv-lost: `curve -o c.png` left no CSV (written over by the PNG?)"]
    return []


def post_modes(work: Path, argv: list) -> list[str]:
    if argv[0] == "ingest":
        paths = [work / "new.h5"]
    else:
        paths = [p for p in (work / "o2").rglob("*") if p.is_file()]
    bad = [p.name for p in paths if p.exists() and not (p.stat().st_mode & 0o044)]
    return [f"output-mode-0600: {bad[:4]} not readable by group/others under umask 022"] if bad else []


def post_no_stale(work: Path, argv: list) -> list[str]:
    if "--no-plots" not in argv:
        return []
    left = [p.name for p in (work / "o3").rglob("*") if p.suffix in (".png", ".pdf")
            or p.name.endswith(".tmp")]
    return [f"stale-outputs: {left[:4]} left from the previous run in o3"] if left else []


GENERATORS = {"control": gen_control, "mat": gen_mat, "mat2": gen_mat_v2, "txt": gen_txt,
              "formats": gen_formats, "manifest": gen_manifest,
              "rig": gen_rig, "runfile": gen_runfile, "cli": gen_cli, "outputs": gen_outputs}


def all_cases(seed: int, families: list[str]) -> list[Case]:
    out = []
    for fam in families:
        seen = set()
        for c in GENERATORS[fam](random.Random(f"{seed}:{fam}")):
            if c.name not in seen:      # random offsets can repeat: keep the first
                seen.add(c.name)
                out.append(c)
    return mark_same_data(out)


#: mutations that change nothing a reader should care about: if ingest accepts the mutant,
#: its samples must equal the unmutated campaign's (regular expressions on the case name)
SAME_DATA = [
    r"^control:", r":ChanLabel=Force\|Accel\|LDV vel\|LDV disp$", r":permute=",
    r":(SampleRate|TrigDelay)=int32$", r":vi_timestamp", r":Navg=", r":SystemClk=",
    r":missing=(OutFunction|vi_timestamp|EULabel|Navg|SystemClk|Tvec|OutF1|CenterFreq)$",
    r"SLm\.clist=\[4, 3, 2, 1\]$", r"label='(Force |LDV vel )'$", r"key='DSPt vna_2 file'$",
    r"SLm\.ovld=", r"SLm\.navg=", r"euscale_fac=delete$", r"SLm\.delete=(ovld|zoomcf|navg)$",
    r":body:(lf|no_trailing_tab|spaces|mixed)", r":encoding=(bom|utf8_mu|latin1_mu)$",
    r":line0\(banner\)", r":line2\(setup\)", r":line6\(eu\)", r":line8\(averages\)",
    r":line7\(overload\)", r":line7:set=", r":line9\(zoom\)=(0|empty)$",
    r":line5\(rate\)=(remove|dup)$",
    r"^manifest:(crlf|bom|quoted|spaces|blank_lines|comment|extra_col|swap_cols|utf16)$",
    r"^rig:replace=.*(Force~|ldv vel)", r"^rig:whole=bom$",
]


def mark_same_data(cases: list[Case]) -> list[Case]:
    for c in cases:
        if c.kind == "campaign" and any(re.search(p, c.name) for p in SAME_DATA):
            c.same_data = True
    return cases


def select(cases: list[Case], n: int | None, seed: int, families: list[str]) -> list[Case]:
    if n is None:
        return cases
    by = defaultdict(list)
    for c in cases:
        by[c.family].append(c)
    total_w = sum(WEIGHTS[f] for f in families)
    picked = []
    for fam in families:
        quota = max(1, round(n * WEIGHTS[fam] / total_w))
        pool = by[fam]
        rnd = random.Random(f"{seed}:pick:{fam}")
        picked += pool if quota >= len(pool) else rnd.sample(pool, quota)
    return picked


# ----------------------------------------------------------------------- baseline

def build_base(tmp: Path, timeout: float) -> dict:
    """The tiny campaign, its run file and a process output; the baseline problems."""
    (tmp / "base").mkdir(parents=True, exist_ok=True)
    b = tmp / "base"
    (b / "scene.toml").write_text(TINY_SCENE, encoding="utf-8")
    (b / "scene_v1.toml").write_text(TINY_SCENE.replace("[campaign]\n", "[campaign]\nmat_version = 1\n"),
                                     encoding="utf-8")

    def step(argv):
        rc, out, err, _ = run_fdlab(argv, b, timeout)
        if rc != 0:
            sys.exit(f"fuzz_inputs: the baseline failed: fdlab {' '.join(argv)} (rc {rc})\n{err}")

    step(["synth", "scene.toml", "-o", "campaign", "--no-progress"])
    step(["synth", "scene_v1.toml", "-o", "campaign_v1", "--no-progress"])
    same = [(b / c / "manifest.csv").read_bytes() for c in ("campaign", "campaign_v1")]
    assert same[0] == same[1], "mat_version changed the manifest of the tiny scene"
    shutil.copy2(b / "campaign_v1" / VOS5, b / "campaign" / VOS5)
    for extra in ("synth.json", "truth.csv"):
        (b / "campaign" / extra).unlink(missing_ok=True)
    step(["ingest", "campaign", "-o", "run.h5", "--no-progress"])
    step(["process", "run.h5", "-o", "out", "--no-plots", "-q"])
    problems = process_problems(b / "out") + runfile_problems(b / "run.h5", len(RECORDS))
    names = sorted(RECORDS)
    have = sorted(p.name for p in (b / "campaign").iterdir() if p.suffix in (".vos", ".txt"))
    assert have == names, f"the tiny scene gave {have}, expected {names}"
    return {"tmp": str(tmp), "campaign": str(b / "campaign"), "run": str(b / "run.h5"),
            "out": str(b / "out"), "baseline_problems": problems}


# ------------------------------------------------------------------------ report

def area_of(call: dict, family: str) -> str:
    """Which developer's area a finding belongs to (by family, command and module)."""
    m = re.search(r"@ fdlab/(\S+?):", call.get("signature", ""))
    mod = m.group(1) if m else ""
    cmd = call["command"]
    if family == "outputs" or mod.startswith("atomic"):
        return "outputs"
    if mod.startswith("io/") or (family in ("mat", "mat2", "txt") and cmd == "ingest"):
        return "readers"
    if family in ("manifest", "rig") and cmd == "ingest":
        return "campaign"
    if cmd in ("simulate", "curve", "synth"):
        return "simulate-synth"
    return "process-runfile"


#: silent-wrong checks about the outputs, one finding whatever the mutation that led there
GENERIC_CHECKS = {"ok-nonfinite", "ok-nan-f_r", "ok-nonpositive", "ok-undersampled",
                  "invalid-json", "nonfinite-samples", "bad-rate", "bad-excitation",
                  "bad-length", "record-count", "bad-mass", "converged-energy",
                  "converged-nonfinite", "coulomb-bound"}


def group_keys(call: dict) -> list[str]:
    """The deduplication keys of a non-clean call: command + error signature (one per
    failed output check for the generic checks)."""
    sig = call["signature"] or f"{call['command']}: {call['outcome']}"
    if call["outcome"] == "silent_wrong":
        ids = {p.split(":")[0].strip() for p in call["reason"].split("; ")}
        generic = sorted(ids & GENERIC_CHECKS)
        if generic and not ids - GENERIC_CHECKS:
            return [f"{call['command']}: {g}" for g in generic]
    return [sig]


def write_findings(path: Path, results: list[dict], argv_line: str, table: str,
                   previous: dict | None, base: dict, cases_run: list | None = None) -> None:
    groups: dict[str, dict[str, dict]] = defaultdict(dict)
    for r in results:
        fam = r["case"]["family"]
        for c in r["calls"]:
            if c["outcome"] in ("accepted", "refused") or c["command"] == "fuzzer":
                continue   # (a "fuzzer" call is an error of this script: see the report)
            area = area_of(c, fam)
            for sig in group_keys(c):
                g = groups[area].setdefault(sig, {"outcome": c["outcome"], "cases": [], "call": c})
                g["cases"].append(r["case"]["name"])
    lines = [f"# fuzz_inputs findings ({time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())})", "",
             f"Run: `{argv_line}`", "", "```", table, "```", ""]
    if base["baseline_problems"]:
        lines += ["Baseline (unmutated tiny campaign) problems, counted once, not per case:", ""]
        lines += [f"- {p}" for p in base["baseline_problems"]] + [""]
    lines += ["Reproduce one case (keeps the mutant, prints the commands):",
              "`PYTHONPATH=$PWD python scripts/fuzz_inputs.py --case 'CASE NAME' --keep /tmp/m`",
              "", "Outcomes: traceback/hang/silent_wrong fail the run; unclear = refused without"
              " naming the file or with a flood; overrefused = a control was refused.", ""]
    order = ["traceback", "hang", "silent_wrong", "overrefused", "unclear"]
    for area in ("readers", "campaign", "simulate-synth", "process-runfile", "outputs"):
        items = groups.get(area, {})
        lines += [f"## {area} ({len(items)} distinct)", ""]
        for sig, g in sorted(items.items(), key=lambda kv: (order.index(kv[1]["outcome"]), kv[0])):
            c = g["call"]
            status = ""
            if previous is not None:
                status = " (new)" if sig not in previous else ""
            cases = g["cases"]
            lines.append(f"- **{g['outcome']}**{status} `{sig}`  ")
            lines.append(f"  {len(cases)} case(s), e.g. `{cases[0]}`"
                         + (f", `{cases[1]}`" if len(cases) > 1 else "") + "  ")
            lines.append(f"  `fdlab {' '.join(map(str, c['argv']))}`: {c['reason'][:300]}  ")
            lines.append(f"  repro: `PYTHONPATH=$PWD python scripts/fuzz_inputs.py --case "
                         f"{cases[0]!r} --keep /tmp/m`")
        lines.append("")
    if previous:
        now = {sig for area in groups.values() for sig in area}
        ran = set(cases_run or ())
        gone = sorted(set(previous) - now)
        fixed = [s for s in gone if previous[s] in ran]
        unknown = [s for s in gone if previous[s] not in ran]
        lines += [f"## fixed since the previous findings ({len(fixed)}: the same case re-run "
                  "and clean)", ""]
        lines += [f"- ~~`{s}`~~ ({previous[s]})" for s in fixed] + [""]
        lines += [f"## not seen, but not re-run in this selection ({len(unknown)})", ""]
        lines += [f"- `{s}` ({previous[s]})" for s in unknown] + [""]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def counts_table(results: list[dict], by: str) -> str:
    rows = Counter()
    keys = []
    for r in results:
        if by == "family":
            k = r["case"]["family"]
            rows[(k, r["outcome"])] += 1
            keys.append(k)
        else:
            for c in r["calls"]:
                rows[(c["command"], c["outcome"])] += 1
                keys.append(c["command"])
    keys = sorted(set(keys), key=lambda k: (FAMILIES + ["ingest", "process", "validate", "info",
                                                        "simulate", "curve", "synth", "report",
                                                        "demo", "fuzzer"]).index(k)
                  if k in FAMILIES + ["ingest", "process", "validate", "info", "simulate",
                                      "curve", "synth", "report", "demo", "fuzzer"] else 99)
    head = f"{by:<10}" + "".join(f"{o:>13}" for o in OUTCOMES) + f"{'total':>8}"
    out = [head]
    for k in keys:
        tot = sum(rows[(k, o)] for o in OUTCOMES)
        out.append(f"{k:<10}" + "".join(f"{rows[(k, o)]:>13}" for o in OUTCOMES) + f"{tot:>8}")
    tot_all = [sum(rows[(k, o)] for k in keys) for o in OUTCOMES]
    out.append(f"{'total':<10}" + "".join(f"{t:>13}" for t in tot_all) + f"{sum(tot_all):>8}")
    return "\n".join(out)


# --------------------------------------------------------------------------- main

def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cases", type=int, default=None,
                    help="number of cases (default 320; --quick 60); 0 = every candidate")
    ap.add_argument("--quick", action="store_true", help="about 60 cases")
    ap.add_argument("--only", default="", help=f"comma-separated families of {FAMILIES}")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per call (default 60)")
    ap.add_argument("--report", type=Path, default=None, help="JSON report of non-clean cases")
    ap.add_argument("--findings", type=Path, default=None,
                    help="markdown list of distinct failures by area")
    ap.add_argument("--previous", type=Path, default=None,
                    help="an earlier --report: mark what got fixed / is new in --findings")
    ap.add_argument("--case", default=None,
                    help="replay the cases whose name contains this ('A||B': either)")
    ap.add_argument("--keep", default=None, help="with --case: keep the mutant in this folder")
    ap.add_argument("--list", action="store_true", help="list the selected cases and exit")
    ap.add_argument("-v", "--verbose", action="store_true", help="print each non-clean case")
    ap.add_argument("--from-report", type=Path, default=None,
                    help="only rewrite --findings from this earlier --report (no run)")
    args = ap.parse_args(argv)
    if args.from_report:
        rep = json.loads(args.from_report.read_text(encoding="utf-8"))
        results = [{"case": {"family": r["family"], "name": r["mutation"]}, "outcome": r["outcome"],
                    "calls": r["calls"]} for r in rep["non_clean"]]
        previous = _previous(args.previous)
        write_findings(args.findings, results, rep["command"], rep["counts_by_family"] + "\n\n"
                       + rep["counts_by_command"], previous,
                       {"baseline_problems": rep["baseline_problems"]}, rep.get("cases"))
        return 0

    families = [f for f in (args.only.split(",") if args.only else FAMILIES) if f]
    bad = [f for f in families if f not in GENERATORS]
    if bad:
        ap.error(f"unknown family {bad}; choose from {FAMILIES}")
    candidates = all_cases(args.seed, families)
    if args.case:
        wanted = args.case.split("||")
        cases = [c for c in candidates if any(w in c.name for w in wanted)]
        if not cases:
            ap.error(f"no case name contains {args.case!r}")
    else:
        n = args.cases if args.cases is not None else (60 if args.quick else 320)
        cases = select(candidates, n or None, args.seed, families)
    if args.list:
        for c in cases:
            print(c.name)
        print(f"{len(cases)} of {len(candidates)} candidates", file=sys.stderr)
        return 0

    started = time.perf_counter()
    os.umask(0o022)   # the output-mode checks assume the usual umask
    tmp = Path(tempfile.mkdtemp(prefix="fdlab-fuzz-"))
    try:
        base = build_base(tmp, args.timeout)
        BASELINE_SUPPRESS.update(p.split(":")[0] for p in base["baseline_problems"])
        BASE_OUT[:] = [base["out"]]
        print(f"fuzz_inputs: fdlab from {REPO}, {len(cases)} cases of {len(candidates)} "
              f"candidates, seed {args.seed}, {args.jobs} jobs", file=sys.stderr)
        for p in base["baseline_problems"]:
            print(f"baseline problem (not counted per case): {p}", file=sys.stderr)
        results = []
        if args.case and (args.keep or len(cases) <= 2):
            for i, c in enumerate(cases):
                keep = None
                if args.keep:
                    keep = args.keep if len(cases) == 1 else f"{args.keep}/{i}"
                    shutil.rmtree(keep, ignore_errors=True)
                r = run_case(c, base, args.timeout, keep)
                results.append(r)
                print(f"\n{c.name}: {r['outcome']}")
                for call in r["calls"]:
                    print(f"  fdlab {' '.join(map(str, call['argv']))} -> rc {call['rc']}, "
                          f"{call['outcome']} {call['reason']}")
                    if call["stderr_tail"]:
                        print("    | " + call["stderr_tail"].replace("\n", "\n    | "))
                if keep:
                    print(f"  kept in {keep}; rerun: cd {keep} && PYTHONPATH={REPO} "
                          f"{sys.executable} -m fdlab " + " ".join(map(str, r["commands"][0])))
        else:
            with cf.ProcessPoolExecutor(max_workers=args.jobs, initializer=_init_worker,
                                        initargs=(sorted(BASELINE_SUPPRESS), base["out"])) as ex:
                futs = {ex.submit(run_case, c, base, args.timeout): c for c in cases}
                for k, fut in enumerate(cf.as_completed(futs), 1):
                    r = fut.result()
                    results.append(r)
                    if args.verbose and r["outcome"] not in ("accepted", "refused"):
                        worst = max(r["calls"], key=lambda c: SEVERITY[c["outcome"]])
                        print(f"[{k}/{len(cases)}] {r['outcome']}: {r['case']['name']}: "
                              f"{worst['reason'][:160]}", file=sys.stderr)
                    elif k % 20 == 0:
                        print(f"[{k}/{len(cases)}] {time.perf_counter() - started:.0f} s",
                              file=sys.stderr)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    results.sort(key=lambda r: (FAMILIES.index(r["case"]["family"]), r["case"]["name"]))
    t1 = counts_table(results, "family")
    t2 = counts_table(results, "command")
    elapsed = time.perf_counter() - started
    print(t1)
    print()
    print(t2)
    n_fail = sum(r["outcome"] in FAILING for r in results)
    print(f"\n{len(results)} cases in {elapsed:.0f} s; {n_fail} with a traceback, hang or "
          "silent wrong result")
    argv_line = "python scripts/fuzz_inputs.py " + " ".join(sys.argv[1:] if argv is None else argv)
    if args.report:
        bad_cases = [r for r in results if r["outcome"] not in ("accepted", "refused")]
        args.report.write_text(json.dumps({
            "command": argv_line, "seconds": round(elapsed, 1), "n_cases": len(results),
            "counts_by_family": t1, "counts_by_command": t2,
            "baseline_problems": base["baseline_problems"],
            "outcomes": dict(Counter(r["outcome"] for r in results)),
            "cases": [r["case"]["name"] for r in results],
            "non_clean": [{"family": r["case"]["family"], "mutation": r["case"]["name"],
                           "outcome": r["outcome"],
                           "calls": [c for c in r["calls"] if c["outcome"] != "accepted"]}
                          for r in bad_cases]}, indent=1), encoding="utf-8")
    if args.findings:
        previous = _previous(args.previous)
        write_findings(args.findings, results, argv_line, t1 + "\n\n" + t2, previous, base,
                       [r["case"]["name"] for r in results])
    return 1 if n_fail else 0


def _previous(path: Path | None) -> dict | None:
    """group key -> an example mutation, of an earlier --report (None: no such report)."""
    if not (path and path.is_file()):
        return None
    prev = json.loads(path.read_text(encoding="utf-8"))
    out = {}
    for r in prev["non_clean"]:
        for c in r["calls"]:
            if c["outcome"] not in ("accepted", "refused"):
                for key in group_keys(c):
                    out.setdefault(key, r["mutation"])
    return out


def _init_worker(suppress: list, out: str) -> None:
    BASELINE_SUPPRESS.update(suppress)
    BASE_OUT[:] = [out]
    os.umask(0o022)


if __name__ == "__main__":
    sys.exit(main())
