"""Which plan backend the service builds: without a broker URL exactly today's local pool and
hub, with celery and redis never imported; with one, the Celery plan queue and the Redis hub,
and no local plan worker process."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from fastapi.testclient import TestClient

from gcs_planner.api.main import create_app
from gcs_planner.distributed.events import RedisEventHub
from gcs_planner.distributed.plan_queue import CeleryPlanQueue
from tests.gcs_planner.api.support import make_settings
from tests.gcs_planner.distributed.plan_cluster import scale_settings

SCALE_OUT_MODULES = ("celery", "kombu", "redis", "billiard")


def test_without_a_broker_the_service_imports_no_scale_out_library(tmp_path: Path) -> None:
    script = (
        "import sys\n"
        "from gcs_planner.api.main import create_app\n"
        "from gcs_planner.core.config import Settings\n"
        "from gcs_planner.jobs.events import EventHub\n"
        "from gcs_planner.jobs.pool import PlanPool\n"
        f"service = create_app(Settings(data_dir={str(tmp_path)!r})).state.service\n"
        "assert type(service.pool) is PlanPool and type(service.hub) is EventHub\n"
        "loaded = {m.split('.')[0] for m in sys.modules}\n"
        f"print(sorted(loaded & {set(SCALE_OUT_MODULES)!r}))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"


def test_with_a_broker_plans_go_to_celery_and_events_through_redis(
    tmp_path: Path, redis_prefix: str
) -> None:
    """(That such a replica runs no plan itself: test_worker_plans, a plan stays queued until a
    worker comes.)"""
    database = str(tmp_path / "db.sqlite")
    app = create_app(scale_settings(tmp_path, database, redis_prefix))
    service = app.state.service
    assert isinstance(service.pool, CeleryPlanQueue) and isinstance(service.hub, RedisEventHub)
    names = service.pool.names
    conf = service.pool.app.conf
    assert conf.broker_transport_options["global_keyprefix"] == names.celery_keyprefix
    with TestClient(app) as client:
        assert client.get("/readyz").json()["workers"] is False  # no worker yet
        assert service.pool.broker_queue_length() == 0


def test_local_mode_is_unchanged(tmp_path: Path) -> None:
    settings = make_settings(tmp_path)
    assert not settings.scale_out
    from gcs_planner.jobs.events import EventHub
    from gcs_planner.jobs.pool import PlanPool

    service = create_app(settings).state.service
    assert type(service.pool) is PlanPool and type(service.hub) is EventHub
