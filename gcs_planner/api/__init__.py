"""The planning service's HTTP API (FastAPI)."""
