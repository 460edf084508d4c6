"""Issue 32 items 2-4: the hostile reader, text and output cases, each run as the CLI under ``timeout``,
``/usr/bin/time -v`` (peak RSS) and ``prlimit --as`` (4 GB address space), so a regression cannot take
the machine down. Prints a table (case, exit code, last line, seconds, peak MB) and writes it to
``benchmarks/results/hostile_readers.json``.

    PYTHONPATH=src python benchmarks/hostile_readers.py [--out FILE] [--timeout S]
"""

from __future__ import annotations

import argparse
import io
import json
import os
import pickle
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
GIBSON = DATA / "gibson3dsg" / "3DSceneGraph_Allensville.npz"
CLI = [sys.executable, "-c", "from beliefscene.cli.main import main; import sys; sys.exit(main())"]
ADDRESS_SPACE = 4_000_000_000


def _scene(path: Path, label: str = "bed") -> Path:
    """A two-room scene JSON with one object labelled ``label``."""
    rooms = [
        {
            "id": "r0",
            "type": "bedroom",
            "bounds": {"min": [0, 0, 0], "max": [4, 4, 3]},
            "objects": [{"id": "o0", "label": label, "position": [1, 1, 0.5]}],
        },
        {"id": "r1", "type": "kitchen", "bounds": {"min": [4, 0, 0], "max": [8, 4, 3]}, "objects": []},
    ]
    path.write_text(json.dumps({"format": "beliefscene.scene/1", "rooms": rooms, "edges": [["r0", "r1"]]}))
    return path


def _laughs(path: Path, depth: int = 9) -> Path:
    """A building.yaml whose grid_map_origin expands to 10**depth numbers through nested aliases."""
    lines = ["a0: &a0 [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]"]
    for k in range(1, depth):
        lines.append(f"a{k}: &a{k} [" + ", ".join([f"*a{k - 1}"] * 10) + "]")
    lines += [
        "floors:",
        "  0:",
        f"    grid_map_origin: *a{depth - 1}",
        "    grid_map_resolution: [0.01, 0.01]",
        "    ground_z: 0",
        "    rooms: {}",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def _unknown_rooms(path: Path, n: int = 200_000) -> Path:
    """The Allensville building.yaml plus ``n`` rooms the scene lacks."""
    text = (DATA / "gibson3dsg" / "Allensville" / "building.yaml").read_text()
    import yaml

    data = yaml.safe_load(text)
    floor = next(iter(data["floors"].values()))
    for k in range(n):
        floor["rooms"][10_000 + k] = {"id": 10_000 + k, "connected_room_ids": []}
    path.write_text(yaml.safe_dump(data))
    return path


def _npz(path: Path, value: object) -> Path:
    """A 3DSG-like .npz whose output.npy is a 0-d object array holding ``value`` (pickled)."""
    buffer = io.BytesIO()
    array = np.empty((), dtype=object)
    array[()] = value
    np.lib.format.write_array(buffer, array, allow_pickle=True)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("output.npy", buffer.getvalue())
    return path


def _aliasing_npz(path: Path, depth: int = 9) -> Path:
    """Object arrays that alias each other: each level an object array of 10 references to the one below."""
    level: object = np.arange(10.0)
    for _ in range(depth - 1):
        array = np.empty(10, dtype=object)
        for i in range(10):
            array[i] = level
        level = array
    room = {"id": 1, "scene_category": "bedroom", "location": level, "size": [4.0, 4.0, 3.0], "floor_number": "A"}
    return _npz(path, {"building": {"name": "alias"}, "room": {1: room}, "object": {}})


def _zip_bomb(path: Path, size: int = 2_000_000_000) -> Path:
    """output.npy of ``size`` zero bytes (a bytes object in the pickle), deflated to about 2 MB."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "|O", "fortran_order": False, "shape": ()})
    archive = zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED)
    with archive, archive.open("output.npy", "w", force_zip64=True) as member:
        member.write(header.getvalue())
        member.write(pickle.BINBYTES8)
        member.write(size.to_bytes(8, "little"))
        chunk = bytes(1 << 24)
        for _ in range(size // len(chunk)):
            member.write(chunk)
        member.write(bytes(size % len(chunk)))
        member.write(b".")
    return path


def _duplicate_regions(path: Path) -> Path:
    text = (ROOT / "tests" / "fixtures" / "tiny.house").read_text()
    lines = text.splitlines()
    regions = [line for line in lines if line.startswith("R ")]
    at = lines.index(regions[-1]) + 1
    lines[at:at] = regions  # every R line twice
    path.write_text("\n".join(lines) + "\n")
    return path


def cases(tmp: Path) -> list[tuple[str, list[str], Path | None]]:
    """(name, CLI arguments, an output whose survival is checked) of each case."""
    scene = _scene(tmp / "scene.json")
    fifo = tmp / "fifo.json"
    os.mkfifo(fifo)
    plan = tmp / "plan.json"
    long_name = str(tmp / ("p" * 300 + ".json"))
    search = ["search", str(scene), "--target", "bed", "--out", str(plan)]
    big_label = _scene(tmp / "big-label.json", "bed" + "x" * 2_000_000)  # one word: a compound?
    gibson = [str(GIBSON)] if GIBSON.is_file() else None
    out: list[tuple[str, list[str], Path | None]] = [
        ("--connectivity /dev/zero", [*search, "--connectivity", "/dev/zero"], None),
        ("--connectivity FIFO", [*search, "--connectivity", str(fifo)], None),
        ("--target lone surrogate", ["search", str(scene), "--target", "be\udcffd", "--out", str(plan)], None),
        ("--target with a newline", ["search", str(scene), "--target", "bed\nerror: x", "--out", str(plan)], None),
        ("--out 300-char name", ["search", str(scene), "--target", "bed", "--out", long_name], None),
        ("--figure 300-char name", [*search, "--figure", str(tmp / ("f" * 300 + ".png"))], None),
        ("2 MB label, predict", ["predict", str(big_label), "--out", str(tmp / "done.json")], None),
        ("2 MB label, search", ["search", str(big_label), "--target", "bed", "--out", str(plan)], None),
        (
            ".npz aliasing object arrays",
            ["convert", str(_aliasing_npz(tmp / "3DSceneGraph_alias.npz")), "--out", str(tmp / "alias.json")],
            None,
        ),
        (
            ".npz zip bomb 2 GB",
            ["convert", str(_zip_bomb(tmp / "3DSceneGraph_bomb.npz")), "--out", str(tmp / "bomb.json")],
            None,
        ),
        (
            ".house duplicate R lines",
            ["convert", str(_duplicate_regions(tmp / "dup.house")), "--out", str(tmp / "dup.json")],
            None,
        ),
    ]
    if gibson:
        yaml_search = ["search", *gibson, "--target", "bed", "--out", str(plan)]
        out += [
            ("building.yaml billion laughs", [*yaml_search, "--connectivity", str(_laughs(tmp / "laughs.yaml"))], None),
            (
                "building.yaml 200 000 unknown rooms",
                [*yaml_search, "--connectivity", str(_unknown_rooms(tmp / "unknown.yaml"))],
                None,
            ),
        ]
    return out


def _figure_fails(tmp: Path) -> tuple[str, list[str], Path]:
    """search --out plan.json --figure fig.png, the figure write failing (file size limit) after plan.json exists."""
    scene = _scene(tmp / "scene2.json")
    plan = tmp / "kept-plan.json"
    plan.write_text('{"old": true}\n')
    return (
        "figure write fails: plan.json kept?",
        ["search", str(scene), "--target", "bed", "--out", str(plan), "--figure", str(tmp / "fig.png")],
        plan,
    )


def run(args: list[str], timeout: int, env: dict[str, str], extra: list[str] | None = None) -> dict[str, object]:
    timing = Path(tempfile.mkstemp(prefix="time-")[1])
    command = [
        "timeout",
        str(timeout),
        "/usr/bin/time",
        "-v",
        "-o",
        str(timing),
        "prlimit",
        f"--as={ADDRESS_SPACE}",
        *(extra or []),
        *CLI,
        *args,
    ]
    start = time.monotonic()
    done = subprocess.run(command, capture_output=True, env=env, stdin=subprocess.DEVNULL)
    seconds = time.monotonic() - start
    stderr = done.stderr.decode("utf-8", "replace")
    peak = re.search(r"Maximum resident set size \(kbytes\): (\d+)", timing.read_text("utf-8", "replace"))
    timing.unlink()
    lines = [line for line in stderr.splitlines() if line.strip()]
    stdout = done.stdout.decode("utf-8", "replace").splitlines()
    return {
        "exit": done.returncode,
        "seconds": round(seconds, 2),
        "peak_mb": round(int(peak.group(1)) / 1024) if peak else None,
        "stderr_lines": len(lines),
        "last": (lines[-1] if lines else (stdout[-1] if stdout else ""))[:150],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "hostile_readers.json"))
    parser.add_argument("--timeout", type=int, default=120)
    parser.add_argument("--only", default=None, help="run the cases whose name holds this text")
    options = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="hostile-"))
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "XDG_CACHE_HOME": str(tmp / "cache")}
    rows = []
    try:
        todo = [*cases(tmp), _figure_fails(tmp)]
        for name, args, kept in todo:
            if options.only and options.only not in name:
                continue
            extra = ["--fsize=20000"] if kept is not None else None
            result = {"case": name, **run(args, options.timeout, env, extra)}
            if kept is not None:
                result["output_kept"] = kept.read_text() == '{"old": true}\n'
            rows.append(result)
            print(
                f"{name:40s} exit {result['exit']:>3}  {result['seconds']:7.2f} s  {result['peak_mb']!s:>6} MB  "
                f"{result['stderr_lines']} lines  {result['last']}",
                flush=True,
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    Path(options.out).parent.mkdir(parents=True, exist_ok=True)
    Path(options.out).write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
