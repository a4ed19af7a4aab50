"""Monte Carlo dispersion campaigns: batched, reproducible, local or on a Dask cluster.

The unit of work is a batch of runs: a matrix of dispersion vectors (one row per run) flown by one
compiled call, ``fly_batch``, which loops over the rows calling the very ``flight.fly`` of a single
simulation and reduces each run's records with ``summary.summarize`` in compiled code. The call
releases the GIL, so local campaigns fly several batches at once on a thread pool (one thread per
core), and on a cluster each Dask task is one batch. Run k's dispersions depend only on
(campaign, seed, k) (``campaign.Campaign.draw``): the batch, the chunking and the host do not matter,
and ``aresim run --campaign F --seed S --case k`` flies the same run k alone.

Entry points: ``run_campaign`` (local or ``scheduler=``), ``write_results`` (runs.parquet, summary.json,
report.txt, figures), ``case_dispersion`` / ``summary_row`` for single runs.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

from ..flight import fly
from ..fsw.controller import N_CMD_OUT, initial_state
from ..fsw.sensors import N_IMU
from ..models.plant import DISP_NAMES, N_DISP, N_OUT
from ..outfile import save_figure, write_whole
from .campaign import REFERENCE_CAMPAIGN, Campaign, CampaignError, load_campaign
from .summary import INT_FIELDS, N_SUMMARY, SUMMARY_FIELDS, row_dict, summarize, summarize_flight

__all__ = ["CampaignError", "Campaign", "load_campaign", "resolve_campaign", "run_campaign", "Results",
           "write_results", "case_dispersion", "case_duration", "summary_row", "write_case_summary",
           "fly_batch", "warm_up", "REFERENCE_CAMPAIGN"]

# --------------------------------------------------------------------------------------------- kernel

_PKG = Path(__file__).resolve().parent.parent
_DEPENDENCIES = ("flight.py", "models", "fsw", "analysis/summary.py", "analysis/montecarlo.py")


def source_stamp():
    """sha256 of the sources the batch kernel is compiled from (flight loop, models, flight software,
    summary). numba's on-disk cache checks only the file of the cached function itself, so a kernel
    cached before an edit of plant.py would keep flying the old physics; the stamp is a closure
    constant of the kernel and part of numba's cache key, so any edit recompiles it."""
    h = hashlib.sha256()
    for dep in _DEPENDENCIES:
        p = _PKG / dep
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.relative_to(_PKG).as_posix().encode())
            h.update(f.read_bytes())
    return h.hexdigest()


@intrinsic
def unowned(typingctx, t):
    """The same value, its arrays (at any depth of a tuple) without an owner (NULL meminfo).

    Every read of a parameter-tuple field in the compiled models increments and decrements the
    reference count of its arrays with an atomic instruction; with no owner those become a null
    test. Same type, same data: the very same compiled ``fly`` runs, bit for bit; the arrays stay
    alive because the caller's Python objects own them for the whole call.
    """
    def codegen(context, builder, sig, args):
        def rec(ty, val):
            if isinstance(ty, types.Array):
                a = context.make_array(ty)(context, builder, value=val)
                a.meminfo = cgutils.get_null_value(a.meminfo.type)
                a.parent = cgutils.get_null_value(a.parent.type)
                return a._getvalue()
            if isinstance(ty, types.BaseTuple):
                return context.make_tuple(builder, ty, [rec(e, builder.extract_value(val, i)) for i, e in enumerate(ty)])
            return val
        return rec(sig.args[0], args[0])
    return t(t), codegen


def _make_kernel(stamp):
    @njit(nogil=True, cache=True)
    def fly_batch(p, gp, cp, dmat, x0, cs0, n_frames, dt, n_sub, g_every, n_delay, omega_e, alpha_qbar_min_psf,
                  out):
        """Fly every row of dmat (runs x N_DISP) for n_frames frames; out[j] = summary of run j.

        The same ``fly`` as ``flight.simulate``, into record arrays reused from run to run.
        """
        if len(stamp) == 0:  # never: ties the compiled code (and numba's cache key) to the sources
            return
        _fly_rows(unowned(p), unowned(gp), unowned(cp), dmat, unowned(x0), unowned(cs0), n_frames, dt, n_sub,
                  g_every, n_delay, omega_e, alpha_qbar_min_psf, out)
    return fly_batch


@njit(nogil=True)
def _fly_rows(p, gp, cp, dmat, x0, cs0, n_frames, dt, n_sub, g_every, n_delay, omega_e, alpha_qbar_min_psf, out):
    n = n_frames
    rec_t = np.zeros(n + 1)
    rec_x = np.zeros((n + 1, x0.shape[0]))
    rec_y = np.zeros((n + 1, N_OUT))
    rec_imu = np.zeros((n + 1, N_IMU))
    rec_qc = np.zeros((n + 1, 4))
    rec_phase = np.zeros(n + 1, dtype=np.int64)
    rec_cmd = np.zeros((n + 1, N_CMD_OUT))
    rec_u = np.zeros((n + 1, 3))
    # not cleared between runs: each flight writes every row that summarize reads (t, x, y of frames
    # 0 .. n, the command and q_cmd of frames 0 .. n - 1)
    for j in range(dmat.shape[0]):
        d = dmat[j].copy()
        fly(p, gp, cp, d, x0, cs0, n, dt, n_sub, g_every, n_delay,
            rec_t, rec_x, rec_y, rec_imu, rec_qc, rec_phase, rec_cmd, rec_u)
        summarize(omega_e, alpha_qbar_min_psf, rec_t, rec_x, rec_y, rec_qc, rec_cmd, n, out[j])


SOURCE_STAMP = source_stamp()
fly_batch = _make_kernel(SOURCE_STAMP)


class _Flyer:
    """A vehicle ready to fly batches of n_frames frames."""

    def __init__(self, veh, n_frames, alpha_qbar_min_psf):
        self.veh = veh
        self.n_frames = int(n_frames)
        self.alpha = float(alpha_qbar_min_psf)
        self.cs0 = initial_state(veh.controller)

    def fly(self, dmat, stop=None):
        """Summaries of the rows of dmat. The compiled call cannot be interrupted, so it flies
        ``RUNS_PER_CALL`` rows at a time: a Ctrl-C (or ``stop``, a threading.Event another thread
        sets) takes effect within one flight whatever the batch size. Each row is flown alone, so
        the split does not change a bit."""
        v = self.veh
        dmat = np.ascontiguousarray(dmat, dtype=np.float64)
        out = np.empty((dmat.shape[0], N_SUMMARY))
        for a in range(0, dmat.shape[0], RUNS_PER_CALL):
            if stop is not None and stop.is_set():
                raise _Stopped()
            b = min(a + RUNS_PER_CALL, dmat.shape[0])
            fly_batch(v.plant, v.guidance, v.controller, dmat[a:b], v.x0, self.cs0, self.n_frames,
                      float(v.dt_frame_s), int(v.n_sub), int(v.guidance_every), int(v.delay_frames),
                      float(v.plant.earth.omega_e_rad_s), self.alpha, out[a:b])
        return out


# one compiled call costs about 25 us beside a flight's 60 ms: one run a call keeps a Ctrl-C prompt
RUNS_PER_CALL = 1


class _Stopped(Exception):
    """A batch abandoned because the campaign is being interrupted."""


def warm_up(campaign=None):
    """Compile (or load from the cache) the batch kernel: one run of one frame."""
    camp = resolve_campaign(campaign)
    veh = camp.load_vehicle()
    _Flyer(veh, 1, camp.alpha_qbar_min_psf).fly(camp.draws(0, 1))


def n_frames_for(veh, duration_s):
    return int(round(float(duration_s) / veh.dt_frame_s))


def case_duration(campaign, veh, duration_s=None):
    """Flight duration of a campaign's runs: the override, else the campaign's, else the vehicle's."""
    from ..vehicle import check_duration
    if duration_s is not None:
        return check_duration(veh, float(duration_s))
    if campaign.duration_s is not None:
        return check_duration(veh, float(campaign.duration_s), f"{campaign.path}: 'campaign.duration_s'")
    return float(veh.duration_s)


# --------------------------------------------------------------------------------------------- progress

class Progress:
    """A progress bar on stderr with rate and remaining time (a line per ~10 % when not a terminal)."""

    def __init__(self, total, label="aresim montecarlo", stream=None, enabled=True):
        self.total = int(total)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        self.tty = enabled and hasattr(self.stream, "isatty") and self.stream.isatty()
        self.t0 = time.perf_counter()
        self.done = 0
        self._last_pct = -1

    def start(self):
        self.t0 = time.perf_counter()
        self.update(0)

    def update(self, done):
        self.done = done
        if not self.enabled:
            return
        el = time.perf_counter() - self.t0
        rate = done / el if el > 0 and done else 0.0
        rem = (self.total - done) / rate if rate > 0 else float("nan")
        width = 30
        filled = int(width * done / self.total) if self.total else width
        text = (f"{self.label}: [{'#' * filled}{'.' * (width - filled)}] {done}/{self.total} runs  "
                f"{rate:5.2f} runs/s  elapsed {_hms(el)}  remaining {_hms(rem)}")
        if self.tty:
            print("\r" + text, end="\n" if done >= self.total else "", file=self.stream, flush=True)
        else:
            pct = int(10 * done / self.total) if self.total else 10
            if pct != self._last_pct or done >= self.total:
                self._last_pct = pct
                print(text, file=self.stream, flush=True)


def _hms(s):
    if not math.isfinite(s):
        return "--:--"
    s = int(round(s))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


# --------------------------------------------------------------------------------------------- runners

def default_threads():
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _chunks(runs, size):
    return [runs[i:i + size] for i in range(0, len(runs), size)]


def _run_indices(runs, first=0):
    if np.isscalar(runs):
        return np.arange(int(first), int(first) + int(runs), dtype=np.int64)
    return np.asarray(runs, dtype=np.int64)


def fly_runs(campaign, seed, runs, duration_s=None, threads=None, batch=2, progress=None):
    """Fly the run indices ``runs`` of a campaign in this process; returns (dmat, summaries).

    Batches of ``batch`` runs go to a pool of ``threads`` threads (default: one per core).
    progress: a callable(done) after each batch.
    """
    veh = campaign.load_vehicle()
    idx = _run_indices(runs)
    dmat = np.empty((idx.size, N_DISP))
    flyer = _Flyer(veh, n_frames_for(veh, case_duration(campaign, veh, duration_s)), campaign.alpha_qbar_min_psf)
    out = np.empty((idx.size, N_SUMMARY))
    threads = max(1, int(threads or default_threads()))
    batch = max(1, int(batch))
    spans = [(a, min(a + batch, idx.size)) for a in range(0, idx.size, batch)]
    done = 0
    stop = threading.Event()

    def job(span):
        # the draws (Python) of one batch overlap the flights (compiled, GIL released) of the others
        a, b = span
        dmat[a:b] = campaign.draws(seed, idx[a:b])
        out[a:b] = flyer.fly(dmat[a:b], stop)
        return b - a

    if threads == 1:
        for span in spans:
            done += job(span)
            if progress:
                progress(done)
        return dmat, out

    ex = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="aresim-mc")
    futs = [ex.submit(job, s) for s in spans]
    try:
        for f in as_completed(futs):
            done += f.result()
            if progress:
                progress(done)
    except BaseException:
        # the running batches stop at their next run, the queued ones never start
        stop.set()
        ex.shutdown(wait=True, cancel_futures=True)
        raise
    ex.shutdown(wait=True)
    return dmat, out


def _dask_task(campaign, seed, runs, duration_s, threads):
    """One Dask task: a batch of runs flown on the worker (dispersions drawn there from (seed, k))."""
    dmat, out = fly_runs(campaign, seed, runs, duration_s, threads=threads, batch=max(1, len(runs) // max(1, threads)))
    return np.asarray(runs, dtype=np.int64), dmat, out


CONNECT_TIMEOUT_S = 10.0  # Dask: connect to the scheduler and hear its answer


def parse_scheduler(address):
    """(host, port) of a ``tcp://HOST:PORT`` scheduler address (HOST may be a bracketed IPv6
    address); any other form is a CampaignError naming --scheduler. Only tcp:// is taken: the other
    Dask transports need options (TLS certificates, UCX) this command does not pass."""
    # by hand: distributed's parse_address/parse_host_port take port 99999, an empty host and one
    # with a path in it, and importing distributed (1.4 s) would slow the options' precheck
    text = str(address)
    bad = CampaignError(f"--scheduler must be a Dask scheduler address tcp://HOST:PORT (port 1-65535), "
                        f"got {text!r}")
    if not text.startswith("tcp://"):
        raise bad
    host, sep, port = text[len("tcp://"):].rpartition(":")
    ipv6 = host.startswith("[") and host.endswith("]")
    host = host[1:-1] if ipv6 else host
    if not sep or not host or any(ch in host for ch in "/?#@[] \t") or (":" in host and not ipv6) \
            or not port.isascii() or not port.isdigit() or not 0 < int(port) < 65536:
        raise bad
    return host, int(port)


def probe_scheduler(address, timeout_s=None):
    """Check that a Dask scheduler answers at ``address`` within ``timeout_s`` (default
    CONNECT_TIMEOUT_S: connect, Dask's handshake, an identity request): a CampaignError says what
    is there otherwise. Dask's own handshake has no deadline, so a port that takes the connection
    and stays silent would hold the client for good."""
    import asyncio
    import socket

    from distributed.comm import connect

    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else float(timeout_s)
    host, port = parse_scheduler(address)
    try:  # refused or unroutable: the errno at once, not after Dask's retries until the deadline
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as e:
        raise CampaignError(f"--scheduler {address}: cannot reach the Dask scheduler: "
                            f"{e.strerror or e}") from None

    async def ask():
        comm = await connect(address, timeout=timeout_s)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    try:
        reply = asyncio.run(asyncio.wait_for(ask(), timeout_s))
    except asyncio.TimeoutError:
        raise CampaignError(f"--scheduler {address}: no Dask scheduler answered within {timeout_s:g} s "
                            "(the port takes connections but does not speak Dask)") from None
    except OSError as e:
        why = e.strerror or str(e.__cause__ or e)
        raise CampaignError(f"--scheduler {address}: cannot reach the Dask scheduler: {why}") from None
    except Exception as e:  # a peer that answers with bytes Dask cannot decode
        raise CampaignError(f"--scheduler {address}: the peer does not answer as a Dask scheduler "
                            f"({type(e).__name__})") from None
    kind = reply.get("type") if isinstance(reply, dict) else None
    if kind != "Scheduler":
        raise CampaignError(f"--scheduler {address}: a Dask {kind or 'peer'} answered, not a scheduler "
                            "(give the scheduler's address)")


def task_key(campaign, seed, runs, duration_s):
    """The Dask key of a task flying ``runs``: a hash of everything its result depends on (the whole
    campaign with its vehicle bytes and controller, the seed, the duration, the run indices, the
    kernel's sources). Tasks of different campaigns on one cluster never share a key, so none
    receives another's result; the same task submitted twice may."""
    import pickle
    h = hashlib.sha256()
    h.update(pickle.dumps((campaign, int(seed), None if duration_s is None else float(duration_s),
                           [int(k) for k in runs], SOURCE_STAMP), protocol=4))
    return f"aresim-mc-{int(runs[0])}-{int(runs[-1])}-{h.hexdigest()[:32]}"


def fly_runs_dask(campaign, seed, runs, scheduler, duration_s=None, chunk=8, worker_threads=1, progress=None):
    """As ``fly_runs`` on a Dask cluster: ``scheduler`` is an address (tcp://host:port) or a Client.

    Each task flies ``chunk`` runs as one batch with ``worker_threads`` threads; run a worker with
    ``--nthreads`` = its cores so that the tasks (which release the GIL) fill them.
    """
    from distributed import Client
    from distributed import as_completed as dask_completed

    own = not isinstance(scheduler, Client)
    if own:
        probe_scheduler(scheduler)
    # a listener that never completes Dask's handshake would otherwise hold the command for minutes
    client = Client(scheduler, set_as_default=False, timeout=f"{CONNECT_TIMEOUT_S}s") if own else scheduler
    try:
        idx = _run_indices(runs)
        pos = {int(k): j for j, k in enumerate(idx)}
        dmat = np.empty((idx.size, N_DISP))
        out = np.empty((idx.size, N_SUMMARY))
        # a key of its own: with the default content hash, a second campaign on the same client gets the
        # key of the first one's data while the scheduler is releasing it ("lost dependencies")
        camp = client.scatter(campaign, broadcast=True, hash=False)
        futs = []
        for c in _chunks(idx, max(1, int(chunk))):
            ks = [int(k) for k in c]
            futs.append(client.submit(_dask_task, camp, seed, ks, duration_s, worker_threads,
                                      key=task_key(campaign, seed, ks, duration_s), pure=False))
        done = 0
        # the client's own loop: a client made with set_as_default=False is nobody's default
        for f in dask_completed(futs, loop=client.loop):
            ks, d, s = f.result()
            rows = [pos[int(k)] for k in ks]
            dmat[rows] = d
            out[rows] = s
            done += len(ks)
            if progress:
                progress(done)
        return dmat, out
    finally:
        if own:
            client.close()


@dataclass
class Results:
    """The outcome of a campaign: run indices, dispersion matrix and summaries (one row per run)."""
    campaign: Campaign
    seed: int
    runs: np.ndarray
    dmat: np.ndarray
    summaries: np.ndarray
    duration_s: float
    n_frames: int
    wall_s: float
    where: str

    def rows(self):
        return [row_dict(int(k), self.summaries[j], self.dmat[j], self.campaign.requirements)
                for j, k in enumerate(self.runs)]

    def column(self, name):
        if name in SUMMARY_FIELDS:
            return self.summaries[:, SUMMARY_FIELDS.index(name)]
        if name in DISP_NAMES:
            return self.dmat[:, DISP_NAMES.index(name)]
        raise KeyError(name)

    def passed(self):
        return np.array([r["pass"] for r in self.rows()], dtype=bool)


def run_campaign(campaign=None, runs=None, seed=None, first=0, duration_s=None, scheduler=None, threads=None,
                 chunk=None, worker_threads=1, progress=True):
    """Fly runs first .. first + runs - 1 of a campaign (path, Campaign or None = the reference).

    Local (default: all cores) or on a Dask cluster (``scheduler``). progress: True for a bar on
    stderr, False for none, or a callable(done, total).
    """
    camp = resolve_campaign(campaign)
    runs = camp.default_runs if runs is None else int(runs)
    seed = camp.default_seed if seed is None else seed
    if runs < 1:
        raise CampaignError("the number of runs must be at least 1")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CampaignError(f"seed must be a non-negative integer, got {seed!r}")
    if isinstance(first, bool) or not isinstance(first, (int, np.integer)) or first < 0:
        raise CampaignError(f"the first run index must be a non-negative integer, got {first!r}")
    veh = camp.load_vehicle()
    duration = case_duration(camp, veh, duration_s)
    if not 0 < duration <= 600:
        raise CampaignError("the flight duration must be in (0, 600] s")
    idx = _run_indices(runs, first)
    bar = None
    if progress is True:
        bar = Progress(idx.size)
        cb = bar.update
    elif callable(progress):
        def cb(done):
            progress(done, idx.size)
    else:
        cb = None
    if scheduler is None:
        warm_up(camp)  # compile before the clock starts
    if bar is not None:
        bar.start()
    t0 = time.perf_counter()
    if scheduler is None:
        threads = threads or default_threads()
        batch = chunk or max(1, min(4, -(-idx.size // threads)))
        dmat, out = fly_runs(camp, int(seed), idx, duration, threads=threads, batch=batch, progress=cb)
        where = f"local, {threads} thread(s)"
    else:
        dmat, out = fly_runs_dask(camp, int(seed), idx, scheduler, duration, chunk=chunk or 8,
                                  worker_threads=worker_threads, progress=cb)
        where = f"dask {scheduler if isinstance(scheduler, str) else scheduler.scheduler.address}, chunks of {chunk or 8}"
    wall = time.perf_counter() - t0
    return Results(camp, int(seed), idx, dmat, out, duration, n_frames_for(veh, duration), wall, where)


def resolve_campaign(campaign):
    """A Campaign from a Campaign, a path, None or "reference" (the shipped reference campaign)."""
    if isinstance(campaign, Campaign):
        return campaign
    if campaign is None or str(campaign) == "reference":
        return load_campaign(REFERENCE_CAMPAIGN)
    return load_campaign(campaign)


# --------------------------------------------------------------------------------------------- single runs

def case_dispersion(campaign, seed, k):
    """(vehicle, dispersion vector) of run k of a campaign: fly it with ``flight.simulate(veh, T, d)``
    (T = ``case_duration(campaign, veh)``) to get the run the batch flies."""
    camp = resolve_campaign(campaign)
    seed = camp.default_seed if seed is None else seed
    veh = camp.load_vehicle()
    return veh, camp.draw(seed, k)


def summary_row(veh, flight, d, run, campaign):
    """The result row of a single flight of run ``run``: the same dict as the batch's row for run k."""
    camp = resolve_campaign(campaign)
    return row_dict(run, summarize_flight(veh, flight, camp.alpha_qbar_min_psf), d, camp.requirements)


def write_case_summary(path, row, campaign, seed, duration_s):
    """Write a single run's summary row as JSON (with the campaign metadata)."""
    camp = resolve_campaign(campaign)
    doc = {"meta": dict(camp.metadata(), seed=int(seed), duration_s=float(duration_s)), "row": _json_clean(row)}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    write_whole(path, json.dumps(doc, indent=1) + "\n")
    return path


def _json_clean(v):
    if isinstance(v, dict):
        return {k: _json_clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_clean(x) for x in v]
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.bool_):
        return bool(v)
    return v


# --------------------------------------------------------------------------------------------- results

def metadata(results, extra=None):
    """Key-value metadata of a result file (str -> str)."""
    import numba

    import aresim
    c = results.campaign
    meta = dict(c.metadata())
    meta.update({
        "seed": str(results.seed), "first_run": str(int(results.runs[0])), "n_runs": str(int(results.runs.size)),
        "duration_s": repr(results.duration_s), "n_frames": str(results.n_frames),
        "pass_fraction_required": repr(c.pass_fraction), "alpha_qbar_min_psf": repr(c.alpha_qbar_min_psf),
        "requirements": json.dumps([{"metric": r.metric, "max": r.max, "min": r.min, "source": r.source}
                                    for r in c.requirements]),
        "dispersions": json.dumps([{"name": d.name, "dist": d.dist, **dict(d.params)} for d in c.dispersions]),
        "disp_names": json.dumps(list(DISP_NAMES)), "summary_fields": json.dumps(list(SUMMARY_FIELDS)),
        "draws": "SeedSequence([seed, k]).spawn(N_DISP)[i] -> Generator(PCG64) for DISP_NAMES[i]",
        "aresim_version": getattr(aresim, "__version__", "0"), "numpy_version": np.__version__,
        "numba_version": numba.__version__, "campaign_toml": c.text,
    })
    if extra:
        meta.update({k: str(v) for k, v in extra.items()})
    return meta


def runs_table(results, extra_meta=None):
    """A pyarrow Table of the runs (one row per run) with the campaign metadata."""
    import pyarrow as pa
    rows = results.rows()
    fields = [pa.field("run", pa.int64())]
    for n in SUMMARY_FIELDS:
        fields.append(pa.field(n, pa.int64() if n in INT_FIELDS else pa.float64()))
    fields += [pa.field("pass", pa.bool_()), pa.field("failed", pa.string())]
    fields += [pa.field(f"disp_{n}", pa.float64()) for n in DISP_NAMES]
    schema = pa.schema(fields, metadata={k.encode(): v.encode() for k, v in metadata(results, extra_meta).items()})
    return pa.Table.from_pylist(rows, schema=schema)


def read_runs(path):
    """(rows as a list of dicts, metadata dict) of a runs.parquet."""
    import pyarrow.parquet as pq
    t = pq.read_table(path)
    meta = {k.decode(): v.decode() for k, v in (t.schema.metadata or {}).items()}
    return t.to_pylist(), meta


def statistics(results):
    """Percentiles of every summary field, pass/fail per requirement, worst runs named by index."""
    from scipy.stats import beta

    c = results.campaign
    rows = results.rows()
    runs = results.runs
    n = runs.size
    passed = np.array([r["pass"] for r in rows], dtype=bool)
    k = int(passed.sum())
    stats = {}
    for name in SUMMARY_FIELDS:
        v = results.column(name)
        fin = v[np.isfinite(v)]
        if fin.size == 0:
            stats[name] = {"n": 0}
            continue
        stats[name] = {"n": int(fin.size), "mean": float(fin.mean()), "std": float(fin.std(ddof=1)) if fin.size > 1 else 0.0,
                       "min": float(fin.min()), "max": float(fin.max()),
                       "min_run": int(runs[np.flatnonzero(v == fin.min())[0]]),
                       "max_run": int(runs[np.flatnonzero(v == fin.max())[0]]),
                       "percentiles": {f"p{p:g}": float(np.percentile(fin, p)) for p in c.percentiles}}
    reqs = []
    for r in c.requirements:
        v = results.column(r.metric)
        excess = r.excess(v)
        ok = excess <= 0.0
        order = np.argsort(-excess, kind="stable")
        worst = [{"run": int(runs[j]), "value": _json_clean(float(v[j])),
                  "excess": _json_clean(float(excess[j]))} for j in order[:c.n_worst]]
        reqs.append({"metric": r.metric, "max": r.max, "min": r.min, "source": r.source,
                     "n_fail": int((~ok).sum()), "fail_runs": [int(x) for x in runs[~ok]],
                     "n_nan": int(np.isnan(v).sum()), "pass": bool(ok.all()), "worst": worst})
    nonfinite = [int(runs[j]) for j, r in enumerate(rows) if r["nonfinite"]]
    lost = {why: [int(runs[j]) for j, r in enumerate(rows) if why in r["failed"].split(",")]
            for why in ("above_ground", "controlled")}
    lower = float(beta.ppf(0.05, k, n - k + 1)) if k > 0 else 0.0
    frac = k / n
    return {"campaign": c.name, "campaign_file": Path(c.path).name, "campaign_sha256": c.sha256,
            "controller": c.controller, "vehicle_file": Path(c.vehicle_path).name,
            "vehicle_sha256": c.vehicle_sha256, "alpha_qbar_min_psf": c.alpha_qbar_min_psf, "seed": results.seed,
            "first_run": int(runs[0]), "n_runs": int(n), "duration_s": results.duration_s,
            "wall_s": results.wall_s, "runs_per_s": n / results.wall_s if results.wall_s > 0 else None,
            "where": results.where, "n_pass": k, "pass_fraction": frac, "pass_fraction_lower95": lower,
            "pass_fraction_required": c.pass_fraction, "campaign_pass": bool(frac >= c.pass_fraction),
            "nonfinite_runs": nonfinite, "below_ground_runs": lost["above_ground"],
            "lost_control_runs": lost["controlled"], "requirements": reqs, "fields": stats}


ALPHA_FIELDS = ("alpha_max_deg", "beta_max_deg", "alpha_total_max_deg")  # NaN when no frame reaches the floor


def report_text(st):
    """A plain-text report of ``statistics``."""
    lines = [f"Monte Carlo campaign '{st['campaign']}' ({st['campaign_file']}), seed {st['seed']}, "
             f"runs {st['first_run']}..{st['first_run'] + st['n_runs'] - 1}, {st['duration_s']:g} s flights, "
             f"{st['controller']} controller, vehicle {st['vehicle_file']}",
             f"flown {st['where']} in {st['wall_s']:.1f} s ({st['runs_per_s'] or 0:.2f} runs/s)", ""]
    lines.append(f"{'requirement':<34} {'limit':>10} {'fail':>6}   worst runs (value)")
    for r in st["requirements"]:
        lim = (f"<= {r['max']:g}" if r["max"] is not None else "") + (f" >= {r['min']:g}" if r["min"] is not None else "")
        worst = ", ".join(f"#{w['run']} ({w['value']:.4g})" if w["value"] is not None else f"#{w['run']} (nan)"
                          for w in r["worst"])
        lines.append(f"{r['metric']:<34} {lim:>10} {r['n_fail']:>6}   {worst}")
        if r.get("n_nan") and r["metric"] in ALPHA_FIELDS:
            lines.append(f"  {r['n_nan']} run(s) without a frame at qbar >= {st['alpha_qbar_min_psf']:g} psf: "
                         f"{r['metric']} not measured, counted as failed")
    for key, what in (("nonfinite_runs", "diverged (non-finite state)"), ("below_ground_runs", "ended below ground"),
                      ("lost_control_runs", "lost control (att. error > 90 deg)")):
        if st.get(key):
            lines.append(f"{what:<34} {'':>10} {len(st[key]):>6}   " + ", ".join(f"#{k}" for k in st[key][:10]))
    lines.append("")
    verdict = "PASS" if st["campaign_pass"] else "FAIL"
    if not st["requirements"]:
        lines.append("the campaign sets no requirements: a run passes when it stays finite, above ground and "
                     "under control")
    lines.append(f"{st['n_pass']}/{st['n_runs']} runs meet every requirement ({100 * st['pass_fraction']:.2f} %, "
                 f"95 % lower bound {100 * st['pass_fraction_lower95']:.2f} %); required "
                 f"{100 * st['pass_fraction_required']:.2f} %: {verdict}")
    lines.append("")
    first = next(iter(st["fields"].values()), {})
    pnames = list(first.get("percentiles", {}).keys())
    lines.append(f"{'field':<26} {'mean':>11} {'std':>10} " + " ".join(f"{p:>10}" for p in pnames)
                 + f" {'max':>10} {'max run':>8}")
    for name, s in st["fields"].items():
        if not s.get("n"):
            lines.append(f"{name:<26} (no finite value)")
            continue
        lines.append(f"{name:<26} {s['mean']:>11.5g} {s['std']:>10.4g} "
                     + " ".join(f"{s['percentiles'][p]:>10.5g}" for p in pnames)
                     + f" {s['max']:>10.5g} {s['max_run']:>8}")
    return "\n".join(lines) + "\n"


def _scatter_pairs(results):
    c = results.campaign
    pairs = [tuple(p) for p in c.scatter]
    disp = [d.name for d in c.dispersions if d.dist not in ("constant", "seed")]
    if results.runs.size >= 3 and disp:
        for r in c.requirements:
            y = results.column(r.metric)
            best, best_c = None, 0.0
            for name in disp:
                x = results.column(name)
                m = np.isfinite(x) & np.isfinite(y)
                if m.sum() < 3 or np.std(x[m]) == 0 or np.std(y[m]) == 0:
                    continue
                cc = abs(float(np.corrcoef(x[m], y[m])[0, 1]))
                if cc > best_c:
                    best, best_c = name, cc
            if best is not None and (best, r.metric) not in pairs:
                pairs.append((best, r.metric))
    return pairs


def plot_results(results, out_dir):
    """Histograms of the requirement fields (and a few more) and scatter plots; returns the files."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    c = results.campaign
    passed = results.passed()
    files = []
    limits = {r.metric: r for r in c.requirements}
    hist = list(dict.fromkeys([r.metric for r in c.requirements]
                              + ["qbar_max_psf", "alpha_max_deg", "qbar_alpha_max_psf_deg", "gimbal_max_deg",
                                 "eta_max", "att_err_max_deg", "burnout_alt_ft", "burnout_v_rel_ft_s"]))
    for name in hist:
        v = results.column(name)
        v = v[np.isfinite(v)]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.hist(v, bins=max(10, min(60, int(np.sqrt(max(v.size, 1))) * 2)), color="tab:blue", alpha=0.8)
        r = limits.get(name)
        for lim in (r.max, r.min) if r else ():
            if lim is not None:
                ax.axvline(lim, color="tab:red", ls="--", label=f"limit {lim:g}")
        if r:
            ax.legend()
        ax.set_xlabel(name)
        ax.set_ylabel("runs")
        ax.set_title(f"{c.name}: {name} ({v.size} runs, seed {results.seed})", fontsize=9)
        fig.tight_layout()
        f = out_dir / f"hist_{name}.png"
        save_figure(fig, f, dpi=100)
        plt.close(fig)
        files.append(f)
    for xn, yn in _scatter_pairs(results):
        x, y = results.column(xn), results.column(yn)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.scatter(x[passed], y[passed], s=8, color="tab:blue", label="pass")
        if (~passed).any():
            ax.scatter(x[~passed], y[~passed], s=12, color="tab:red", marker="x", label="fail")
        r = limits.get(yn)
        for lim in (r.max, r.min) if r else ():
            if lim is not None:
                ax.axhline(lim, color="tab:red", ls="--")
        ax.set_xlabel(xn)
        ax.set_ylabel(yn)
        ax.legend(fontsize=8)
        ax.set_title(f"{c.name}: {yn} vs {xn}", fontsize=9)
        fig.tight_layout()
        f = out_dir / f"scatter_{yn}__{xn}.png"
        save_figure(fig, f, dpi=100)
        plt.close(fig)
        files.append(f)
    return files


def write_results(results, out_dir, plots=True, extra_meta=None):
    """DIR/runs.parquet, DIR/report.txt, DIR/plots/*.png and, last, DIR/summary.json; returns
    (statistics, files: runs.parquet, summary.json, report.txt, then the figures).

    Each file is written whole or not at all. summary.json, written last, marks a complete set: the
    earlier campaign's summary.json and report.txt go first, so an interrupted write leaves whole
    files and no summary.json, never a set that reads as complete."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name in ("summary.json", "report.txt"):
        (out / name).unlink(missing_ok=True)
    for pattern in ("hist_*.png", "scatter_*.png"):  # an earlier campaign's figures would sit beside these results
        for old in (out / "plots").glob(pattern):
            old.unlink()
    st = statistics(results)
    sink = pa.BufferOutputStream()
    pq.write_table(runs_table(results, extra_meta), sink)
    write_whole(out / "runs.parquet", sink.getvalue().to_pybytes())
    write_whole(out / "report.txt", report_text(st))
    figures = plot_results(results, out / "plots") if plots else []
    write_whole(out / "summary.json", json.dumps(_json_clean(st), indent=1) + "\n")
    return st, [out / "runs.parquet", out / "summary.json", out / "report.txt"] + figures
