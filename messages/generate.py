"""Regenerate ``aresim_pb2.py`` from ``aresim.proto`` with grpcio-tools' bundled protoc (``make proto``).

    python -m aresim.messages.generate [--check]

--check compiles into a scratch folder and exits 1 if the committed file differs (the test suite's
guard that the .proto stays the one definition).
"""
import sys
import tempfile
from pathlib import Path
from aresim.argtypes import Parser

HERE = Path(__file__).resolve().parent


def compile_proto(out_dir):
    """Write aresim_pb2.py for messages/aresim.proto into out_dir; returns its path."""
    import grpc_tools
    from grpc_tools import protoc
    include = Path(grpc_tools.__file__).parent / "_proto"
    rc = protoc.main(["protoc", f"-I{HERE}", f"-I{include}", f"--python_out={out_dir}", str(HERE / "aresim.proto")])
    if rc != 0:
        raise RuntimeError(f"protoc failed on {HERE / 'aresim.proto'} (exit {rc})")
    return Path(out_dir) / "aresim_pb2.py"


def main(argv=None):
    p = Parser(prog="python -m aresim.messages.generate", description=__doc__.split("\n")[0])
    p.add_argument("--check", action="store_true", help="compare with the committed file instead of writing it")
    a = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        new = compile_proto(tmp).read_bytes()
    target = HERE / "aresim_pb2.py"
    if a.check:
        same = target.is_file() and target.read_bytes() == new
        print(f"{target.name}: {'up to date' if same else 'differs from aresim.proto: run make proto'}")
        return 0 if same else 1
    target.write_bytes(new)
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
