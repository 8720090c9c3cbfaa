"""Batch validation of STEP collections: every file in an isolated worker process (time and
memory limits; a crash is a result, not the end of the run), results in a transactional SQLite
store keyed by file content, settings and version (a rerun recomputes nothing), a local process
pool or a Dask cluster, and self-contained reports."""
