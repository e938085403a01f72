"""Scale-out mode (`GCS_PLANNER_BROKER_URL`): plans run as Celery tasks on `gcs-planner worker`
processes, vehicle links live in one `gcs-planner vehicles` process, and events cross processes
through Redis. Without a broker URL none of this is imported: the local pool runs the plans."""
