"""``aresim compile``: fill numba's cache with every compiled entry point (``make`` runs it at install)."""
import sys


def register(sub):
    p = sub.add_parser("compile", help="compile the flight code into the cache now (make does it at install)")
    p.add_argument("--force", action="store_true", help="compile even if the cache is already complete")
    p.set_defaults(func=run)


def run(args):
    import aresim
    from aresim import warm
    from aresim.cli.main import UserError
    if aresim.CACHE_UNWRITABLE is not None:
        raise UserError(f"cannot write the compile cache {aresim.CACHE_UNWRITABLE} (XDG_CACHE_HOME, else "
                        f"~/.cache): give a folder this user can write")

    def say(line):
        print(line, file=sys.stderr, flush=True)

    if warm.is_warm() and not args.force:
        say("aresim compile: the cache is complete")
        return 0
    total = warm.compile_all(say)
    say(f"aresim compile: done in {total:.1f} s")
    return 0
