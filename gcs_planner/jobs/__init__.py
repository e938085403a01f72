"""Background work for the service: the plan worker process pool and the upload threads."""
