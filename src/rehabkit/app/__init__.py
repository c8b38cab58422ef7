"""The rehabkit console: ``rehabkit serve`` (FastAPI + an offline front end)."""
