"""Campaign trials on a Dask distributed cluster (``gcs tune --scheduler tcp://HOST:8786``).

Only the flying moves: each Dask worker thread keeps a simulator + flight-controller pair
of its own on the worker's machine (ports claimed per host, see gcs.processes) and flies
the trials it is given; the swarm, the trial log and ``--resume`` stay with the client in
gcs.campaign, so a seed gives the same campaign here as on local pairs. Trials are
submitted impure (never de-duplicated or cached) with a unique key per submission. A trial
that raises is retried by Dask up to TRIAL_RETRIES times; a trial whose worker dies is
re-run elsewhere by the scheduler, up to its ``allowed-failures``. Needs the ``cluster``
extra; nothing on the local path imports this module.
"""
from __future__ import annotations

import functools
import hashlib
import itertools
import tempfile
import threading
import uuid
from pathlib import Path

from gcs.campaign import TRIAL_RETRIES, CampaignError, Worker, scenario_of
from gcs.missionfile import Mission

CONNECT_TIMEOUT_S = 10.0
_local = threading.local()
_index = itertools.count()
_index_lock = threading.Lock()


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """SHA-256 over the source of every quadtune package: client and workers must agree."""
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in ("quadlib", "sitl", "fc", "gcs"):
        for f in sorted((root / pkg).rglob("*")):
            if f.suffix in (".py", ".yaml") and "__pycache__" not in f.parts:
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
    return h.hexdigest()


def _worker(controller: str, mission: Mission, vehicle_text: str | None = None) -> Worker:
    """This thread's pair on this Dask worker for the campaign's controller, mission and
    scenario (the vehicle file's text, written here; None: the simulator's default): one
    pair per scenario, the thread's pairs remade when the controller or mission changes."""
    pairs = getattr(_local, "pairs", None)
    if pairs is None or pairs["campaign"] != (controller, mission):
        for w in (pairs or {}).get("workers", {}).values():
            w.stop()
        pairs = _local.pairs = {"campaign": (controller, mission), "workers": {}}
    w = pairs["workers"].get(vehicle_text)
    if w is None:
        with _index_lock:
            index = next(_index)
        log_dir = Path(tempfile.mkdtemp(prefix="quadtune-dask-"))
        vehicle = None
        if vehicle_text is not None:
            vehicle = log_dir / "vehicle.yaml"
            vehicle.write_text(vehicle_text)
        w = pairs["workers"][vehicle_text] = Worker(index, controller, mission, log_dir, vehicle=vehicle)
    return w


def fly_trial(controller: str, mission: Mission, params: dict, timeout_s: float, fingerprint: str,
              keep_data: bool = False, vehicle_text: str | None = None):
    """Runs on a Dask worker: one trial on this thread's pair for its scenario, as Worker.fly."""
    if fingerprint != code_fingerprint():
        raise CampaignError("this Dask worker runs different quadtune code from the client: "
                            "install the same version on every machine")
    return _worker(controller, mission, vehicle_text).fly(params, timeout_s, keep_data)


class DaskPool:
    """The campaign's pool (as gcs.campaign.LocalPool) backed by a Dask scheduler."""

    def __init__(self, address: str, controller: str, mission: Mission,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S, vehicles=(None,)):
        try:
            from distributed import Client
        except ImportError:
            raise CampaignError("--scheduler needs Dask: pip install 'quadtune[cluster]'") from None
        self.controller, self.mission = controller, mission
        # each scenario's vehicle file travels as its text: a worker machine need not have it
        self.vehicles = [None if v is None else Path(v).read_text() for v in vehicles]
        self.fingerprint = code_fingerprint()
        try:
            self.client = Client(address, timeout=connect_timeout_s, set_as_default=False)
        except Exception as exc:  # noqa: BLE001 - Dask raises OSError, TimeoutError or ValueError here
            detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise CampaignError(f"cannot reach the Dask scheduler at {address}: {detail}") from None

    def threads(self) -> int:
        return sum(self.client.nthreads().values())

    def _submit(self, params: dict, timeout_s: float, keep_data: bool, name: str, scenario: int = 0):
        return self.client.submit(fly_trial, self.controller, self.mission, params, timeout_s, self.fingerprint,
                                  keep_data, self.vehicles[scenario], pure=False, retries=TRIAL_RETRIES,
                                  key=f"quadtune-{name}-{uuid.uuid4().hex}")

    def fly(self, trials: list, timeout_s: float, on_result) -> None:
        """As LocalPool.fly: every result is handed over as it lands; the first trial that
        failed for good is raised once the others have landed, so none is lost."""
        from distributed import as_completed

        futures = {self._submit(params, timeout_s, False, "trial-" + "-".join(map(str, key if isinstance(key, tuple)
                                                                                   else (key,))), scenario_of(key)): key
                   for key, params in trials}
        error = None
        for fut in as_completed(futures, loop=self.client.loop):
            key = futures[fut]
            try:
                summary = fut.result()
            except Exception as exc:  # noqa: BLE001 - the task's own error, or KilledWorker
                if error is None:
                    error = CampaignError(f"trial {key} failed on the cluster after retries; last: "
                                          f"{type(exc).__name__}: {exc}")
                continue
            on_result(key, summary)
        if error is not None:
            raise error

    def fly_with_data(self, params: dict, timeout_s: float):
        try:
            return self._submit(params, timeout_s, True, "best").result()
        except Exception as exc:  # noqa: BLE001
            raise CampaignError(f"re-flying the best trial on the cluster failed: {type(exc).__name__}: {exc}") from None

    def close(self) -> None:
        self.client.close()
