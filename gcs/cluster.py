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

from gcs.campaign import TRIAL_RETRIES, CampaignError, Worker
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


def _worker(controller: str, mission: Mission) -> Worker:
    """This thread's pair on this Dask worker, (re)made for the campaign's controller and mission."""
    w = getattr(_local, "worker", None)
    if w is None or w.controller != controller or w.mission != mission:
        if w is not None:
            w.stop()
        with _index_lock:
            index = next(_index)
        w = Worker(index, controller, mission, Path(tempfile.mkdtemp(prefix="quadtune-dask-")))
        _local.worker = w
    return w


def fly_trial(controller: str, mission: Mission, params: dict, timeout_s: float, fingerprint: str,
              keep_data: bool = False):
    """Runs on a Dask worker: one trial on this thread's pair, as Worker.fly."""
    if fingerprint != code_fingerprint():
        raise CampaignError("this Dask worker runs different quadtune code from the client: "
                            "install the same version on every machine")
    return _worker(controller, mission).fly(params, timeout_s, keep_data)


class DaskPool:
    """The campaign's pool (as gcs.campaign.LocalPool) backed by a Dask scheduler."""

    def __init__(self, address: str, controller: str, mission: Mission,
                 connect_timeout_s: float = CONNECT_TIMEOUT_S):
        try:
            from distributed import Client
        except ImportError:
            raise CampaignError("--scheduler needs Dask: pip install 'quadtune[cluster]'") from None
        self.controller, self.mission = controller, mission
        self.fingerprint = code_fingerprint()
        try:
            self.client = Client(address, timeout=connect_timeout_s, set_as_default=False)
        except Exception as exc:  # noqa: BLE001 - Dask raises OSError, TimeoutError or ValueError here
            detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise CampaignError(f"cannot reach the Dask scheduler at {address}: {detail}") from None

    def threads(self) -> int:
        return sum(self.client.nthreads().values())

    def _submit(self, params: dict, timeout_s: float, keep_data: bool, name: str):
        return self.client.submit(fly_trial, self.controller, self.mission, params, timeout_s, self.fingerprint,
                                  keep_data, pure=False, retries=TRIAL_RETRIES,
                                  key=f"quadtune-{name}-{uuid.uuid4().hex}")

    def fly(self, trials: list, timeout_s: float, on_result) -> None:
        """As LocalPool.fly: every result is handed over as it lands; the first trial that
        failed for good is raised once the others have landed, so none is lost."""
        from distributed import as_completed

        futures = {self._submit(params, timeout_s, False, f"trial-{key[0]}-{key[1]}"): key for key, params in trials}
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
