"""Make what a crash (or a full disk) left of a recording readable again: MCAP segments and ``.rrd`` files.

    sapling recover RUN_DIR        # every segment and .rrd of a run
    sapling recover FILE.mcap ...  # single files

An MCAP segment cut short (the recorder killed between two flushes, or the disk full) holds whole records
up to some point and then part of one. :func:`complete_mcap` cuts it back to the end of its last whole
record and appends a data-end record and a footer (without a summary section, which the MCAP format makes
optional; readers then read the file linearly, as ``mcap.reader.make_reader(...).iter_messages()`` does).
That needs about 40 bytes, so it works on a nearly full disk, and it keeps every message that was on disk.

An ``.rrd`` without its footer is rewritten by Rerun's own ``rerun rrd merge --continue-on-error`` (which keeps
every whole chunk) into a file that ``rerun rrd verify`` accepts.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import struct
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from mcap.opcode import Opcode

__all__ = ["RecoverResult", "complete_mcap", "mcap_state", "recover_paths", "recover_rrd", "rrd_complete"]

MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, content length
_FOOTER_CONTENT = 8 + 8 + 4


@dataclass(frozen=True)
class RecoverResult:
    """What became of one file: ``action`` is ``complete`` (nothing to do), ``recovered``, or ``failed``
    (``detail`` says why)."""

    path: Path
    action: str
    detail: str = ""


def _scan(f) -> tuple[int, int | None, bool]:
    """(offset after the last whole record, offset after the data-end record if any, whether the file ends
    with a whole footer and the closing magic)."""
    size = os.fstat(f.fileno()).st_size
    f.seek(0)
    if f.read(len(MAGIC)) != MAGIC:
        raise ValueError("not an MCAP file (no MCAP magic at its start)")
    offset = len(MAGIC)
    data_end: int | None = None
    while offset + _RECORD_HEAD.size <= size:
        f.seek(offset)
        opcode, length = _RECORD_HEAD.unpack(f.read(_RECORD_HEAD.size))
        end = offset + _RECORD_HEAD.size + length
        if end > size or length > size:
            break
        if opcode == Opcode.FOOTER:
            f.seek(end)
            return offset, data_end, length == _FOOTER_CONTENT and f.read(len(MAGIC)) == MAGIC
        offset = end
        if opcode == Opcode.DATA_END:
            data_end = end
    return offset, data_end, False


def mcap_state(path: Path | str) -> str:
    """``complete`` (a footer and the closing magic), ``incomplete`` (cut short), or ``not mcap``."""
    try:
        with open(path, "rb") as f:
            _, _, whole = _scan(f)
    except ValueError:
        return "not mcap"
    return "complete" if whole else "incomplete"


def complete_mcap(path: Path | str) -> RecoverResult:
    """Cut an MCAP file back to its last whole record and close it with a data end and a footer, in place."""
    path = Path(path)
    try:
        with open(path, "r+b") as f:
            last, data_end, whole = _scan(f)
            if whole:
                return RecoverResult(path, "complete")
            cut = data_end if data_end is not None else last
            f.truncate(cut)
            f.seek(cut)
            tail = b""
            if data_end is None:
                tail += _RECORD_HEAD.pack(Opcode.DATA_END, 4) + struct.pack("<I", 0)
            tail += _RECORD_HEAD.pack(Opcode.FOOTER, _FOOTER_CONTENT) + struct.pack("<QQI", 0, 0, 0) + MAGIC
            f.write(tail)
            f.flush()
            os.fsync(f.fileno())
    except ValueError as exc:
        return RecoverResult(path, "failed", str(exc))
    except OSError as exc:
        return RecoverResult(path, "failed", f"{exc.strerror or exc}")
    return RecoverResult(path, "recovered", f"closed after {cut} bytes of whole records")


def _rerun_cli() -> str | None:
    exe = Path(sys.executable).with_name("rerun")
    return str(exe) if exe.exists() else shutil.which("rerun")


def rrd_complete(path: Path | str, timeout_s: float = 120.0) -> bool | None:
    """Whether ``rerun rrd verify`` accepts the file (None when the ``rerun`` command is not there)."""
    cli = _rerun_cli()
    if cli is None:
        return None
    done = subprocess.run([cli, "rrd", "verify", str(path)], capture_output=True, text=True, timeout=timeout_s,
                          check=False)
    return done.returncode == 0


def recover_rrd(path: Path | str, timeout_s: float = 600.0) -> RecoverResult:
    """Rewrite an ``.rrd`` that ``rerun rrd verify`` refuses (a missing footer) with every whole chunk it holds."""
    path = Path(path)
    ok = rrd_complete(path)
    if ok is None:
        return RecoverResult(path, "failed", "the rerun command (from rerun-sdk) is not installed")
    if ok:
        return RecoverResult(path, "complete")
    tmp = path.with_name(f".{path.name}.recovering")
    cli = _rerun_cli()
    done = subprocess.run([cli, "rrd", "merge", "--continue-on-error", str(path), "-o", str(tmp)],  # type: ignore[list-item]
                          capture_output=True, text=True, timeout=timeout_s, check=False)
    if done.returncode != 0 or not tmp.exists() or not rrd_complete(tmp):
        with contextlib.suppress(OSError):
            tmp.unlink()
        tail = (done.stderr or done.stdout).strip().splitlines()[-1:] or [""]
        return RecoverResult(path, "failed", f"rerun rrd merge could not rewrite it: {tail[0]}")
    tmp.replace(path)
    return RecoverResult(path, "recovered", "rewritten with every whole chunk")


def recover_paths(paths: list[Path]) -> list[RecoverResult]:
    """Recover every ``.mcap`` and ``.rrd`` among ``paths`` (folders: the files in them)."""
    files: list[Path] = []
    for p in paths:
        if p.is_dir():
            files += sorted(p.glob("*.mcap")) + sorted(p.glob("*.rrd"))
        else:
            files.append(p)
    out = []
    for f in files:
        if f.suffix == ".mcap":
            out.append(complete_mcap(f))
        elif f.suffix == ".rrd":
            out.append(recover_rrd(f))
        else:
            out.append(RecoverResult(f, "failed", "not a .mcap or .rrd file"))
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `sapling recover`."""
    parser.add_argument("paths", type=Path, nargs="+", metavar="RUN_DIR|FILE",
                        help="a run directory (every .mcap and .rrd in it) or recording files")


def run(args: argparse.Namespace) -> int:
    """Recover the files; print one line each; exit 1 if any could not be recovered, 2 for a missing path."""
    missing = [p for p in args.paths if not p.exists()]
    if missing:
        print(f"sapling recover: error: {missing[0]} does not exist", file=sys.stderr)
        return 2
    results = recover_paths(list(args.paths))
    if not results:
        print(f"sapling recover: no .mcap or .rrd files in {', '.join(map(str, args.paths))}")
        return 0
    for r in results:
        print(f"{r.action:9s} {r.path}" + (f": {r.detail}" if r.detail else ""))
    return 1 if any(r.action == "failed" for r in results) else 0
