"""The archive of a run: its directory, lock and ``run.json`` sessions (``rundir``), the
append-only evaluation journal (``journal``), the checkpoint format (``checkpoint``), the
Parquet tables rebuilt from the journal (``tables``) and atomic writes (``atomic``).

Generic storage: nothing here knows about objectives, algorithms or the model.
"""
