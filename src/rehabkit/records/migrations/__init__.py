"""The schema's migrations (Alembic): ``scripts/versions/`` holds one script per revision, from the first schema on.

A new revision is written with Alembic's ``revision`` command against this folder (``alembic -c`` is not
needed: :func:`alembic_config` gives the configuration) and :data:`HEAD` is moved to it; the tests check that
:data:`HEAD` is the scripts' head, that the migrations build exactly the tables of :mod:`rehabkit.records.models`
on SQLite and on PostgreSQL, and that every revision upgrades from the one before with data in it.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["HEAD", "REVISIONS", "alembic_config", "run_upgrade", "schema_revision"]

#: The schema revisions, oldest first; the last is the schema this rehabkit writes.
REVISIONS = ("0001", "0002", "0003")
HEAD = REVISIONS[-1]

FOLDER = Path(__file__).resolve().parent


def alembic_config(db=None):
    """Alembic's configuration for this folder (and, given a :class:`~rehabkit.records.database.Database`, its
    connection string)."""
    from alembic.config import Config

    config = Config()
    config.set_main_option("script_location", str(FOLDER / "scripts"))
    if db is not None:
        config.set_main_option("sqlalchemy.url", db.url.replace("%", "%%"))
    return config


def run_upgrade(db, revision: str = "head") -> None:
    """Migrate the database to ``revision`` (default the newest), each step in its own transaction."""
    from alembic import command

    config = alembic_config(db)
    with db.engine.connect() as connection:
        config.attributes["connection"] = connection
        command.upgrade(config, revision)
        connection.commit()


def schema_revision(db) -> str | None:
    """The revision the database's schema is at (Alembic's ``alembic_version``), or None if it has none."""
    from sqlalchemy import inspect, text

    with db.engine.connect() as c:
        if "alembic_version" not in inspect(c).get_table_names():
            return None
        rows = c.execute(text("SELECT version_num FROM alembic_version")).fetchall()
    return rows[0][0] if rows else None
