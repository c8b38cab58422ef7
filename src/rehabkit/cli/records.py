"""``rehabkit patient``, ``rehabkit sessions`` and ``rehabkit db``: the clinic's records from the command line.

Every command takes ``--database URL`` (else ``$REHABKIT_DATABASE_URL``, else SQLite in the user's data folder:
``docs/records.md``). What a command changes is recorded in the audit log under ``$REHABKIT_USER``, else the
operating system's user name. Limits are given and shown in human units (deg, mm/s, N).
"""

from __future__ import annotations

import getpass
import math
import os
from typing import Annotated

import typer

from rehabkit.cli.common import console, emit, prepare_out, table

DatabaseOpt = Annotated[
    str | None,
    typer.Option("--database", help="sqlite:///PATH or postgresql://USER@HOST/DB (default $REHABKIT_DATABASE_URL, "
                 "else SQLite in the user's data folder)."),
]  # fmt: skip
JsonOpt = Annotated[bool, typer.Option("--json", help="Print JSON instead of tables.")]

patient_app = typer.Typer(help="Patients, their limits and their data.", no_args_is_help=True, add_completion=False)
sessions_app = typer.Typer(help="The sessions stored for a patient.", no_args_is_help=True, add_completion=False)
db_app = typer.Typer(help="The records database: its schema and where it is.", no_args_is_help=True,
                     add_completion=False)  # fmt: skip
programme_app = typer.Typer(help="The clinic's library of therapy programmes.", no_args_is_help=True,
                            add_completion=False)  # fmt: skip
account_app = typer.Typer(help="The console's accounts: therapists and administrators.", no_args_is_help=True,
                          add_completion=False)  # fmt: skip


@patient_app.callback()
def _patients() -> None:
    """Patients, their limits and their data."""


@sessions_app.callback()
def _sessions() -> None:
    """The sessions stored for a patient."""


@db_app.callback()
def _db() -> None:
    """The records database: its schema and where it is."""


@account_app.callback()
def _accounts() -> None:
    """The console's accounts: therapists and administrators (rehabkit serve; docs/records.md)."""


def actor() -> str:
    """Who the command line acts as, for the audit log: ``$REHABKIT_USER``, else the operating system's user."""
    name = os.environ.get("REHABKIT_USER", "").strip()
    if name:
        return name[:64]
    try:
        return getpass.getuser()[:64]
    except (KeyError, OSError):
        return f"uid-{os.getuid()}" if hasattr(os, "getuid") else "unknown"


def _open(database: str | None):
    from rehabkit.records.database import open_database

    return open_database(database)


def _patient_rows(p) -> list[list]:
    rows = [["identifier", p.identifier], ["name", p.name or "-"],
            ["date of birth", p.date_of_birth.isoformat() if p.date_of_birth else "-"],
            ["affected side", p.affected_side.value], ["sessions", p.sessions],
            ["added", p.created_at.strftime("%Y-%m-%d %H:%M UTC")]]  # fmt: skip
    if p.notes:
        rows.append(["notes", p.notes])
    return rows


@patient_app.command("add")
def add(
    identifier: Annotated[str, typer.Argument(help="The clinic's identifier (unique; no spaces or slashes).")],
    name: Annotated[str | None, typer.Option(help="Name (optional: records can stay pseudonymised).")] = None,
    born: Annotated[str | None, typer.Option(help="Date of birth, YYYY-MM-DD.")] = None,
    side: Annotated[str, typer.Option(help="Affected side: left, right, both or unknown.")] = "unknown",
    notes: Annotated[str, typer.Option(help="Free notes.")] = "",
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Add a patient."""
    from rehabkit.records.patients import add_patient

    with _open(database) as db:
        p = add_patient(db, identifier, name=name, date_of_birth=born, affected_side=side, notes=notes, actor=actor())
    emit(p.as_dict(), as_json, lambda _: console.print(f"added patient {p.identifier}", highlight=False))


@patient_app.command("list")
def list_(
    search: Annotated[str | None, typer.Option(help="Only those whose identifier or name contains this.")] = None,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """List the patients."""
    from rehabkit.records.patients import list_patients

    with _open(database) as db:
        found = list_patients(db, search)

    def render(_):
        if not found:
            console.print("no patients" + (f" matching {search!r}" if search else ""), highlight=False)
            return
        table("Patients", ["identifier", "name", "born", "side", "sessions", "limits"],
              [[p.identifier, p.name or "-", p.date_of_birth.isoformat() if p.date_of_birth else "-",
                p.affected_side.value, p.sessions, len(p.limits)] for p in found])  # fmt: skip

    emit({"patients": [p.as_dict() for p in found]}, as_json, render)


@patient_app.command("show")
def show(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show a patient with its limits."""
    from rehabkit.records.patients import get_patient

    with _open(database) as db:
        p = get_patient(db, identifier)

    def render(_):
        table(f"Patient {p.identifier}", ["field", "value"], _patient_rows(p))
        _limits_table(p)

    emit(p.as_dict(), as_json, render)


def _limits_table(p) -> None:
    from rehabkit.records.patients import limit_in_human_units

    if not p.limits:
        console.print("no limits of its own: the robot's apply", highlight=False)
        return
    rows = []
    for q, (hard, soft) in sorted(p.limits.items(), key=lambda kv: list(type(kv[0])).index(kv[0])):
        h = limit_in_human_units(q, hard, soft)
        rows.append([q.value, f"{h['hard']:g} {h['unit']}", "-" if h["soft"] is None else f"{h['soft']:g} {h['unit']}"])
    table(f"Limits of {p.identifier}", ["quantity", "hard (stops)", "soft (slows)"], rows)


@patient_app.command("edit")
def edit(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    name: Annotated[str | None, typer.Option(help="New name ('' removes it).")] = None,
    born: Annotated[str | None, typer.Option(help="New date of birth, YYYY-MM-DD ('' removes it).")] = None,
    side: Annotated[str | None, typer.Option(help="New affected side: left, right, both or unknown.")] = None,
    notes: Annotated[str | None, typer.Option(help="New notes (replace the old).")] = None,
    new_identifier: Annotated[str | None, typer.Option("--identifier", help="A new identifier.")] = None,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Change a patient's details."""
    from rehabkit.errors import InvalidParameterError
    from rehabkit.records.patients import edit_patient

    changes = {k: v for k, v in {"name": name, "date_of_birth": born, "affected_side": side, "notes": notes,
                                 "identifier": new_identifier}.items() if v is not None}  # fmt: skip
    if not changes:
        raise InvalidParameterError("nothing to change: give --name, --born, --side, --notes or --identifier")
    with _open(database) as db:
        p = edit_patient(db, identifier, actor=actor(), **changes)
    emit(p.as_dict(), as_json, lambda _: console.print(f"patient {p.identifier} changed", highlight=False))


@patient_app.command("delete")
def delete(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    yes: Annotated[
        bool, typer.Option("--yes", help="Delete without asking (required when not on a terminal).")
    ] = False,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Delete a patient with everything that belongs to them (limits, sessions, records)."""
    import sys

    from rehabkit.errors import InvalidParameterError
    from rehabkit.records.patients import delete_patient, get_patient

    with _open(database) as db:
        p = get_patient(db, identifier)
        if not yes:
            if not sys.stdin.isatty():
                raise InvalidParameterError(f"deleting patient {p.identifier} needs --yes (no terminal to ask on)")
            if not typer.confirm(f"Delete patient {p.identifier} and their {p.sessions} session(s)? This cannot be "
                                 "undone"):  # fmt: skip
                raise typer.Exit(1)
        gone = delete_patient(db, identifier, actor=actor())
    emit(gone, as_json, lambda g: console.print(f"deleted patient {g['identifier']}: {g['sessions']} session(s), "
                                                f"{g['limits']} limit(s)", highlight=False))  # fmt: skip


def _parse_setting(text: str) -> tuple[str, float, float | None]:
    """``QUANTITY=HARD`` or ``QUANTITY=HARD:SOFT`` (human units) as ``(quantity, hard, soft)``."""
    from rehabkit.errors import InvalidParameterError

    name, sep, values = text.partition("=")
    hard_text, _, soft_text = values.partition(":")
    try:
        if not sep:
            raise ValueError
        hard = float(hard_text)
        soft = float(soft_text) if soft_text else None
    except ValueError:
        raise InvalidParameterError(f"--set {text[:60]!r} is not QUANTITY=HARD or QUANTITY=HARD:SOFT (numbers in "
                                    "deg, mm/s or N)") from None  # fmt: skip
    if not math.isfinite(hard) or (soft is not None and not math.isfinite(soft)):
        raise InvalidParameterError(f"--set {text[:60]!r}: the limits must be finite numbers")
    return name.strip(), hard, soft


@patient_app.command("limits")
def limits(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    set_: Annotated[
        list[str] | None,
        typer.Option("--set", help="QUANTITY=HARD[:SOFT] (repeatable): dorsiflexion, plantarflexion, adduction, "
                     "abduction, eversion, inversion (deg), speed (a carriage's, mm/s), interaction-load (N)."),
    ] = None,  # fmt: skip
    clear: Annotated[list[str] | None, typer.Option("--clear", help="QUANTITY whose limit goes (repeatable).")] = None,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show a patient's limits, or set and clear them.

    The hard value stops a session (category 1); beyond the soft one, inside the hard, the programme slows."""
    from rehabkit.records.patients import clear_limit, get_patient, limit_from_human_units, set_limit

    settings = [_parse_setting(t) for t in set_ or []]
    with _open(database) as db:
        p = get_patient(db, identifier)
        for name, hard, soft in settings:
            p = set_limit(db, p.identifier, name, *limit_from_human_units(name, hard, soft), actor=actor())
        for name in clear or []:
            p = clear_limit(db, p.identifier, name, actor=actor())
    emit(p.as_dict()["limits"], as_json, lambda _: _limits_table(p))


@patient_app.command("model")
def model(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    set_: Annotated[
        str | None,
        typer.Option("--set", help="The patient's simulated ankle: normal, stiff, spastic or a patient TOML file "
                     "(docs/assessment.md)."),
    ] = None,  # fmt: skip
    clear: Annotated[bool, typer.Option("--clear", help="Forget the patient's simulated ankle.")] = False,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show a patient's simulated ankle (the model a simulated session or assessment of them uses), or set it."""
    from rehabkit.patient import load_patient, patient_toml
    from rehabkit.records.assessments import clear_patient_model, get_patient_model, set_patient_model

    if set_ is not None and clear:
        raise ValueError("give either --set or --clear, not both")
    with _open(database) as db:
        if set_ is not None:
            set_patient_model(db, identifier, load_patient(set_), actor=actor())
        elif clear:
            clear_patient_model(db, identifier, actor=actor())
        found = get_patient_model(db, identifier)
    text = None if found is None else patient_toml(found)

    def render(_):
        if text is None:
            console.print(f"no simulated ankle kept for {identifier}", highlight=False)
        else:
            console.print(text, highlight=False, markup=False)

    emit({"patient": identifier, "model_toml": text}, as_json, render)


@patient_app.command("assessments")
def assessments(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """A patient's assessments side by side: range of motion, stiffness and stretch reflex, oldest first."""
    from rehabkit.records.assessments import assessment_progress, list_assessments

    with _open(database) as db:
        found = list_assessments(db, identifier)
    progress = assessment_progress(found)

    def render(_):
        if not found:
            console.print(f"no assessments stored for {identifier}", highlight=False)
            return
        heads = [f"#{n} {d}" for n, d in zip(progress["number"], progress["date"], strict=True)]
        rows = [[key] + ["-" if v is None else f"{v:.2f}" for v in values]
                for key, values in progress.items() if key not in ("number", "date")]  # fmt: skip
        table(f"Assessments of {identifier}", ["measure", *heads], rows)

    emit({"assessments": [a.as_dict() for a in found], "progress": progress}, as_json, render)


@patient_app.command("export")
def export(
    identifier: Annotated[str, typer.Argument(help="The patient's identifier.")],
    out: Annotated[str, typer.Option(help="The folder to write (patient.json, sessions.csv, one file per session).")],
    format_: Annotated[str, typer.Option("--format", help="csv or parquet.")] = "csv",
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Export a patient's data: its details and limits, its sessions' summary, each session's time series."""
    from rehabkit.records.export import check_format, export_patient

    check_format(format_)
    staged = prepare_out(out)
    with _open(database) as db:
        files = export_patient(db, identifier, staged.path, format_)
    files = staged.publish(files)
    emit({"files": files}, as_json, lambda _: console.print(f"exported {identifier}: {len(files)} files in {out}",
                                                           highlight=False))  # fmt: skip


@sessions_app.command("list")
def sessions_list(
    patient: Annotated[str, typer.Option("--patient", help="The patient's identifier.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """List a patient's sessions, oldest first."""
    from rehabkit.records.sessions import list_sessions

    with _open(database) as db:
        found = list_sessions(db, patient)

    def render(_):
        if not found:
            console.print(f"no sessions stored for {patient}", highlight=False)
            return
        table(f"Sessions of {patient}", ["#", "started (UTC)", "length s", "plant", "outcome", "RMS error mm"],
              [[s.number, s.started_at.strftime("%Y-%m-%d %H:%M"), s.metrics.get("duration_s"), s.plant,
                s.outcome if s.stop_reason is None else f"stopped: {s.stop_reason}",
                s.metrics.get("rms_actuator_error_mm")] for s in found])  # fmt: skip

    emit({"sessions": [_session_summary(s) for s in found]}, as_json, render)


def _session_summary(s) -> dict:
    d = s.as_dict()
    d.pop("programme_toml")
    return d


@sessions_app.command("show")
def sessions_show(
    number: Annotated[int, typer.Argument(help="The session's number (sessions list).")],
    patient: Annotated[str, typer.Option("--patient", help="The patient's identifier.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Show one of a patient's sessions: what ran, how it ended, its metrics."""
    from rehabkit.records.sessions import load_session

    with _open(database) as db:
        info, record = load_session(db, patient, number)
    payload = {**_session_summary(info), "record_rows": len(record)}

    def render(_):
        rows = [["patient", info.patient], ["started (UTC)", info.started_at.isoformat(timespec="seconds")],
                ["ended (UTC)", info.ended_at.isoformat(timespec="seconds")], ["geometry", info.geometry],
                ["mode", info.mode], ["plant", info.plant], ["device", info.device or "-"],
                ["therapist", info.therapist or "-"], ["outcome", info.outcome],
                ["stop", "-" if info.stop_reason is None else f"{info.stop_reason} (category {info.stop_category})"],
                ["record rows", len(record)]]  # fmt: skip
        rows += [[k, v] for k, v in info.metrics.items() if isinstance(v, (int, float, str)) and k != "stop_reason"]
        table(f"Session {info.number}", ["field", "value"], rows)

    emit(payload, as_json, render)


@db_app.command("upgrade")
def upgrade(database: DatabaseOpt = None, as_json: JsonOpt = False) -> None:
    """Migrate the database's schema to this rehabkit's (a new database is created). Back it up first."""
    from rehabkit.records.database import open_database, schema_revision

    with open_database(database, upgrade=True) as db:
        payload = {"database": db.shown_url, "revision": schema_revision(db)}
    emit(payload, as_json, lambda p: console.print(f"{p['database']}: schema at revision {p['revision']}",
                                                   highlight=False))  # fmt: skip


@db_app.command("status")
def status(database: DatabaseOpt = None, as_json: JsonOpt = False) -> None:
    """Where the database is, its schema revision and what it holds."""
    from sqlalchemy import func, select

    from rehabkit.records.database import schema_revision
    from rehabkit.records.models import AuditEntry, Patient, Therapist, TherapySession

    with _open(database) as db:
        with db.reading() as s:
            counts = {name: s.scalar(select(func.count()).select_from(model))
                      for name, model in (("therapists", Therapist), ("patients", Patient),
                                          ("sessions", TherapySession), ("audit_entries", AuditEntry))}  # fmt: skip
        payload = {"database": db.shown_url, "dialect": db.dialect, "revision": schema_revision(db), **counts,
                   "integrity_problems": db.integrity_problems()}  # fmt: skip

    def render(p):
        table("Records database", ["", ""], [[k, v if not isinstance(v, list) else (len(v) or "none")]
                                             for k, v in p.items()])  # fmt: skip

    emit(payload, as_json, render)


@db_app.command("audit")
def audit(
    patient: Annotated[str | None, typer.Option("--patient", help="That patient's entries only.")] = None,
    limit: Annotated[int, typer.Option("--limit", help="The newest this many entries.", min=1, max=100000)] = 50,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Who changed what and when (patients, limits, sessions, accounts, programmes), newest first."""
    from rehabkit.records.patients import audit_log

    with _open(database) as db:
        entries = audit_log(db, patient, limit)

    def render(rows):
        def change(e):
            after = e["after"] or {}
            return ", ".join(f"{k}={v}" for k, v in after.items() if k != "toml")[:80] or "-"

        table("Audit log", ["when (UTC)", "who", "did", "what", "change"],
              [[e["at"][:19].replace("T", " "), e["actor"], e["action"], f"{e['entity']} {e['entity_id']}",
                change(e)] for e in rows])  # fmt: skip

    emit(entries, as_json, render)


def report(
    patient: Annotated[str, typer.Option("--patient", help="The patient's identifier.")],
    out: Annotated[str, typer.Option(help="The folder to write: progress.html, progress.pdf and the plots.")],
    format_: Annotated[str, typer.Option("--format", help="html, pdf or both.")] = "both",
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """A patient's progress report: their limits, every session, the range reached and the tracking as plots."""
    from rehabkit.errors import InvalidParameterError
    from rehabkit.reports.progress import progress_report

    formats = {"both": ("html", "pdf"), "html": ("html",), "pdf": ("pdf",)}.get(format_)
    if formats is None:
        raise InvalidParameterError(f"--format {format_[:20]!r} is not html, pdf or both")
    staged = prepare_out(out)
    with _open(database) as db:
        files = progress_report(db, patient, staged.path, formats)
    files = staged.publish(files)
    emit({"files": files}, as_json, lambda _: console.print("Report: " + ", ".join(
        files[k] for k in ("html", "pdf") if k in files), highlight=False))  # fmt: skip


# --- accounts ------------------------------------------------------------------------------------------------


def _password(stdin: bool, confirm: bool = True) -> str:
    """The password: the first line of stdin with ``--password-stdin``, else asked twice without echo."""
    import sys

    from rehabkit.errors import InvalidParameterError

    if stdin:
        return sys.stdin.readline().rstrip("\r\n")
    try:
        terminal = sys.stdin.isatty()
    except (AttributeError, ValueError, OSError):
        terminal = False
    if not terminal:  # a prompt on a pipe would echo the password, or wait for nothing
        raise InvalidParameterError("the password is asked on a terminal: without one, give it on the first line of "
                                    "stdin with --password-stdin")  # fmt: skip
    return typer.prompt("Password", hide_input=True, confirmation_prompt=confirm)


PasswordStdinOpt = Annotated[
    bool, typer.Option("--password-stdin", help="Read the password from the first line of stdin (else it is asked).")
]


@account_app.command("add")
def account_add(
    username: Annotated[str, typer.Argument(help="2 to 64 of a-z, 0-9, '_', '.', '-'.")],
    role: Annotated[str, typer.Option("--role", help="therapist or administrator.")] = "therapist",
    name: Annotated[str, typer.Option("--name", help="The name the console shows.")] = "",
    password_stdin: PasswordStdinOpt = False,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Add an account to the console (on this machine: whoever may run the command line here may add one).

    The password (at least 10 characters) is kept only as its argon2id hash."""
    from rehabkit.records.accounts import add_account, check_password, check_username

    check_username(username)  # before the password is asked
    password = check_password(_password(password_stdin))
    with _open(database) as db:
        made = add_account(db, username, password, role=role, display_name=name, by=None)
    emit(made.as_dict(), as_json, lambda a: console.print(f"added {a['role']} {a['username']}", highlight=False))


@account_app.command("list")
def account_list(database: DatabaseOpt = None, as_json: JsonOpt = False) -> None:
    """The accounts, closed ones too."""
    from rehabkit.records.accounts import list_accounts

    with _open(database) as db:
        found = [a.as_dict() for a in list_accounts(db)]

    def render(rows):
        table("Accounts", ["username", "name", "role", "open"],
              [[a["username"], a["display_name"] or "-", a["role"], "yes" if a["active"] else "closed"]
               for a in rows])  # fmt: skip

    emit(found, as_json, render)


@account_app.command("close")
def account_close(
    username: Annotated[str, typer.Argument(help="The account to close.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Close an account: it cannot sign in again, its signed-in sessions end; the sessions it ran keep its name.
    The last administrator cannot be closed."""
    from rehabkit.records.accounts import close_account

    with _open(database) as db:
        closed = close_account(db, username, by=None)
    emit(closed.as_dict(), as_json, lambda a: console.print(f"closed {a['username']}", highlight=False))


@account_app.command("password")
def account_password(
    username: Annotated[str, typer.Argument(help="The account.")],
    password_stdin: PasswordStdinOpt = False,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Set an account's password (its signed-in sessions end)."""
    from rehabkit.records.accounts import check_password, set_password

    password = check_password(_password(password_stdin))
    with _open(database) as db:
        set_password(db, username, password, by=None)
    emit({"username": username.strip().lower(), "password": "changed"}, as_json,
         lambda d: console.print(f"password of {d['username']} changed", highlight=False))  # fmt: skip


# --- programme templates -------------------------------------------------------------------------------------


@programme_app.callback()
def _programmes() -> None:
    """The clinic's library of therapy programmes (run one: rehabkit ankle therapy --template NAME)."""


@programme_app.command("save")
def programme_save(
    name: Annotated[str, typer.Argument(help="The template's name.")],
    programme: Annotated[str, typer.Option("--programme", help="A programme TOML file, or an example: "
                                           "flexion-extension, inversion-eversion, flexion-and-abduction.")],
    replace: Annotated[bool, typer.Option("--replace", help="Replace a template of that name.")] = False,
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Keep a programme in the library under NAME."""
    from rehabkit.records.programmes import save_template
    from rehabkit.trajectories.therapy import load_programme

    prog = load_programme(programme)
    with _open(database) as db:
        saved = save_template(db, name, prog, actor=actor(), replace=replace)
    emit(saved.as_dict(), as_json, lambda t: console.print(f"saved programme template {t['name']!r}",
                                                           highlight=False))  # fmt: skip


@programme_app.command("list")
def programme_list(database: DatabaseOpt = None, as_json: JsonOpt = False) -> None:
    """The library's programmes."""
    from rehabkit.records.programmes import list_templates

    with _open(database) as db:
        found = [t.as_dict() for t in list_templates(db)]

    def render(rows):
        def movements(p):
            return ", ".join(f"{m['name']} +{m['positive_deg']:g}/-{m['negative_deg']:g} deg" for m in p["movement"])

        table("Programme templates", ["name", "mode", "movements", "repetitions", "rep/min", "saved"],
              [[t["name"], t["programme"]["mode"], movements(t["programme"]), t["programme"]["repetitions"],
                t["programme"]["rate_rep_per_min"], t["created_at"][:10]] for t in rows])  # fmt: skip

    emit(found, as_json, render)


@programme_app.command("show")
def programme_show(
    name: Annotated[str, typer.Argument(help="The template's name.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """A template as a programme TOML file (rehabkit programme show NAME > file.toml)."""
    from rehabkit.records.programmes import get_template

    with _open(database) as db:
        found = get_template(db, name)
    emit(found.as_dict(), as_json, lambda _: typer.echo(found.programme.to_toml(), nl=False))


@programme_app.command("delete")
def programme_delete(
    name: Annotated[str, typer.Argument(help="The template's name.")],
    database: DatabaseOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Delete a template (the sessions that ran it keep their own copy of the programme)."""
    from rehabkit.records.programmes import delete_template

    with _open(database) as db:
        delete_template(db, name, actor=actor())
    emit({"deleted": name}, as_json, lambda d: console.print(f"deleted programme template {d['deleted']!r}",
                                                              highlight=False))  # fmt: skip
