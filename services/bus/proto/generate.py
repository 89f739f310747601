"""Regenerate (or check) the Python code of Sapling's own bus schema, ``sapling/v1/bus.proto``.

    python -m services.bus.proto.generate          # rewrite sapling/v1/bus_pb2.py and .pyi
    python -m services.bus.proto.generate --check  # exit 1 if the checked-in code does not match the .proto

Needs ``grpcio-tools`` (it carries ``protoc``); the checked-in code is made with grpcio-tools 1.71.0, whose
protoc 29 writes code that runs on protobuf >= 5.29 (a newer protoc would raise that floor for every user).
Install it apart from the project so it does not pin the project's protobuf::

    python -m venv /tmp/protoc && /tmp/protoc/bin/pip install grpcio-tools==1.71.0 && \\
        /tmp/protoc/bin/python services/bus/proto/generate.py
"""

from __future__ import annotations

import argparse
import difflib
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = "sapling/v1/bus.proto"
OUTPUTS = ("sapling/v1/bus_pb2.py", "sapling/v1/bus_pb2.pyi")
PROTOC_PIN = "grpcio-tools==1.71.0"


def _protoc(out: Path) -> None:
    try:
        import grpc_tools
        from grpc_tools import protoc
    except ImportError:
        raise SystemExit(f"generate: needs grpcio-tools ({PROTOC_PIN}); see this module's docstring") from None
    include = Path(grpc_tools.__file__).parent / "_proto"
    code = protoc.main(["protoc", f"-I{HERE}", f"-I{include}", f"--python_out={out}", f"--pyi_out={out}",
                        str(HERE / SOURCE)])
    if code != 0:
        raise SystemExit(f"generate: protoc failed on {HERE / SOURCE} (exit {code})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.bus.proto.generate", description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="only compare; exit 1 when the checked-in code is stale")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        _protoc(Path(tmp))
        stale = []
        for name in OUTPUTS:
            fresh = (Path(tmp) / name).read_text()
            target = HERE / name
            current = target.read_text() if target.exists() else ""
            if fresh == current:
                continue
            if args.check:
                stale.append(name)
                sys.stdout.writelines(difflib.unified_diff(current.splitlines(True), fresh.splitlines(True),
                                                           f"checked-in {name}", f"generated {name}", n=1))
            else:
                target.write_text(fresh)
                print(f"wrote {target}")
    if stale:
        print(f"generate: {', '.join(stale)} do not match {SOURCE}: run python -m services.bus.proto.generate",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
