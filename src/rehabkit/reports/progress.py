"""A patient's progress report: who, which limits, every session in one table, and the progress as plots; HTML
(self-contained) and PDF (printable, A4).

The report reads the sessions' rows only (their metrics, and the range each reached, which is stored with the
session); a session stored without it has its record read once.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

from rehabkit.io import atomic_write_with, save_figure
from rehabkit.mechanisms.ankle.session import STOP_EXPLANATIONS
from rehabkit.reports.html import write_html_report

__all__ = ["REPORT_FORMATS", "progress_report"]

REPORT_FORMATS = ("html", "pdf")

#: The session table's first columns (then one per direction a session moved in: the range it reached, deg).
_COLUMNS = ("#", "date (UTC)", "length (s)", "plant / device", "outcome", "RMS tracking error (mm)")


def _outcome(s) -> str:
    if s.stop_reason is None:
        return "completed"
    why = STOP_EXPLANATIONS.get(s.stop_reason, s.stop_reason)
    return f"stopped (category {s.stop_category}): {why}"


def _reached(db, s) -> dict:
    from rehabkit.mechanisms.ankle.closed_loop import ClosedLoopResult
    from rehabkit.records.sessions import load_session, range_reached

    if "reached_deg" in s.metrics:
        return s.metrics["reached_deg"]
    _, record = load_session(db, s.patient, s.number)  # stored before the range was kept with the row
    return range_reached(ClosedLoopResult(record=record, plant=s.plant))


def _fmt(v, digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


ASSESSMENTS_SHOWN = 8
"""The newest assessments a progress report lines up (a page's width)."""


def progress_report(db, identifier: str, out_dir: str | Path, formats=REPORT_FORMATS) -> dict[str, str]:
    """Write a patient's progress report into ``out_dir``: ``progress.html`` and ``progress.pdf``, and the plots.

    Parameters
    ----------
    db : Database
    identifier : str
        The patient's.
    out_dir : str or Path
        Created if needed; every file is written atomically.
    formats : sequence of str
        ``"html"``, ``"pdf"`` or both.

    Returns
    -------
    dict of str to str
        ``{"html": path, "pdf": path, "range_of_motion": path, "tracking": path}`` (those written).

    Raises
    ------
    NotFoundError
        No such patient.
    InvalidParameterError
        An unknown format.

    Examples
    --------
    >>> import tempfile
    >>> from rehabkit.records import open_database
    >>> from rehabkit.records.patients import add_patient
    >>> folder = tempfile.TemporaryDirectory()
    >>> db = open_database(f"sqlite:///{folder.name}/r.db")
    >>> _ = add_patient(db, "P-1", actor="ana")
    >>> sorted(progress_report(db, "P-1", f"{folder.name}/report"))
    ['html', 'pdf', 'range_of_motion', 'tracking']
    >>> db.close(); folder.cleanup()
    """
    from rehabkit.errors import InvalidParameterError
    from rehabkit.records.patients import get_patient, limit_in_human_units
    from rehabkit.records.sessions import DIRECTIONS, list_sessions
    from rehabkit.viz.progress import progress_figures

    formats = tuple(formats)
    unknown = [f for f in formats if f not in REPORT_FORMATS]
    if unknown or not formats:
        raise InvalidParameterError(f"report format {(unknown or [''])[0]!r} is not html or pdf")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    patient = get_patient(db, identifier)
    sessions = list_sessions(db, patient.identifier)
    reached = [_reached(db, s) for s in sessions]
    limits_h = {q.value: limit_in_human_units(q, *v) for q, v in patient.limits.items()}
    title = f"Progress of patient {patient.identifier}"
    made = dt.datetime.now(dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    who = [("identifier", patient.identifier), ("name", patient.name or "(pseudonymised)"),
           ("date of birth", patient.date_of_birth.isoformat() if patient.date_of_birth else "-"),
           ("affected side", patient.affected_side.value), ("sessions", str(len(sessions))),
           ("report made", made)]  # fmt: skip
    if patient.notes:
        who.append(("notes", patient.notes))
    limit_rows = [(name, f"{h['hard']:g} {h['unit']}", "-" if h["soft"] is None else f"{h['soft']:g} {h['unit']}")
                  for name, h in limits_h.items()]  # fmt: skip
    moved = [d for d in DIRECTIONS if any(r.get(d) is not None for r in reached)]  # the directions any session went
    columns = (*_COLUMNS, *(f"{d} (deg)" for d in moved))
    rows, short = [], []
    for s, r in zip(sessions, reached):
        where = s.plant if s.device is None else f"device {s.device}"
        common = (str(s.number), s.started_at.strftime("%Y-%m-%d %H:%M"), _fmt(s.metrics.get("duration_s"), 1), where)
        angles = tuple(_fmt(r.get(d), 1) for d in moved)
        rms = _fmt(s.metrics.get("rms_actuator_error_mm"))
        rows.append((*common, _outcome(s), rms, *angles))
        brief = "completed" if s.stop_reason is None else f"stopped: {s.stop_reason}, cat. {s.stop_category}"
        short.append((*common, brief, rms, *angles))
    stops = sorted({s.stop_reason for s in sessions if s.stop_reason is not None})
    glossary = [(r, STOP_EXPLANATIONS.get(r, r)) for r in stops]
    labels = [f"{s.number} ({s.started_at:%m-%d})" for s in sessions]
    directions = {d: [r.get(d) for r in reached] for d in DIRECTIONS}
    figs = progress_figures(labels, directions, {k: h["hard"] for k, h in limits_h.items() if h["unit"] == "deg"},
                            [s.metrics.get("rms_actuator_error_mm") for s in sessions],
                            [s.stop_reason is not None for s in sessions])  # fmt: skip
    from rehabkit.records.assessments import assessment_progress, list_assessments
    from rehabkit.viz.progress import assessment_figure

    assessed = list_assessments(db, patient.identifier)[-ASSESSMENTS_SHOWN:]
    progress = assessment_progress(assessed)
    a_columns = ("measure", *(f"#{n} {d}" for n, d in zip(progress["number"], progress["date"], strict=True)))
    a_rows = [(key, *(_fmt(v, 2) for v in values)) for key, values in progress.items() if key not in ("number", "date")]
    if assessed:
        figs.append(assessment_figure(progress))
    files: dict[str, str] = {}
    pngs = []
    for fig in figs:
        pngs.append(save_figure(fig, out / f"{fig.get_label()}.png"))
        files[fig.get_label()] = str(pngs[-1])
    if "html" in formats:
        files["html"] = str(_write_html(out / "progress.html", title, who, limit_rows, columns, rows, pngs,
                                        (a_columns, a_rows)))  # fmt: skip
    if "pdf" in formats:
        files["pdf"] = str(_write_pdf(out / "progress.pdf", title, who, limit_rows, columns, short, glossary, figs,
                                      (a_columns, a_rows)))  # fmt: skip
    return files


def _write_html(path: Path, title: str, who, limit_rows, columns, rows, pngs, assessments) -> Path:
    no_limits = [("none of the patient's own: the robot's apply", "", "")]
    no_sessions = [("-", "no sessions yet", *[""] * (len(columns) - 2))]
    a_columns, a_rows = assessments
    return write_html_report(path, title, {}, pngs, header=[
        ("Patient", (), who),
        ("Limits (hard: the session stops; soft: the programme slows)", ("quantity", "hard", "soft"),
         limit_rows or no_limits),
        ("Sessions", columns, rows or no_sessions),
        ("Assessments (range of motion, stiffness, stretch reflex)", a_columns if a_rows else ("measure", ""),
         a_rows or [("no assessments yet", "")]),
    ])  # fmt: skip


def _write_pdf(path: Path, title: str, who, limit_rows, columns, rows, glossary, figs, assessments) -> Path:
    """A4 pages through matplotlib's PDF writer: the patient and the limits, the sessions (30 to a page) with what
    each stop means, the plots."""
    from matplotlib.backends.backend_pdf import PdfPages
    from matplotlib.figure import Figure

    a4 = (8.27, 11.69)
    row_height = 0.018

    def page_with(tables, heading):
        fig = Figure(figsize=a4)
        fig.text(0.07, 0.95, heading, fontsize=15, weight="bold")
        top = 0.91
        for caption, cols, body, widths in tables:
            fig.text(0.07, top, caption, fontsize=11, weight="bold")
            cells = [list(map(str, r)) for r in body] or [["-"] * len(widths)]
            height = row_height * (len(cells) + (1 if cols else 0))
            ax = fig.add_axes((0.07, top - 0.012 - height, 0.86, height))
            ax.axis("off")
            t = ax.table(cellText=cells, colLabels=list(cols) if cols else None, colWidths=widths, cellLoc="left",
                         bbox=(0, 0, 1, 1))  # fmt: skip
            t.auto_set_font_size(False)
            t.set_fontsize(7)
            top -= height + 0.05
        return fig

    def draw(pdf):
        none = [("none of the patient's own: the robot's apply", "", "")]
        first = [("Patient", (), who, (0.3, 0.7)),
                 ("Limits (hard: the session stops; soft: the programme slows)", ("quantity", "hard", "soft"),
                  limit_rows or none, (0.5, 0.25, 0.25))]  # fmt: skip
        pdf.savefig(page_with(first, title))
        base = (0.05, 0.15, 0.07, 0.1, 0.25, 0.1)
        extra = len(columns) - len(base)
        widths = (*base, *([0.28 / extra] * extra)) if extra else base
        heads = tuple(c.replace(" (deg)", "\n(deg)").replace("RMS tracking error (mm)", "RMS error\n(mm)")
                      for c in columns)  # fmt: skip
        for start in range(0, max(len(rows), 1), 30):
            tables = [("Sessions", heads, [tuple(_short(v) for v in r) for r in rows[start : start + 30]], widths)]
            if glossary and start + 30 >= len(rows):
                tables.append(("The stops", ("reason", "what happened"), glossary, (0.25, 0.75)))
            pdf.savefig(page_with(tables, f"{title}: sessions"))
        a_columns, a_rows = assessments
        if a_rows:
            first_width = 0.34
            rest = (1.0 - first_width) / max(1, len(a_columns) - 1)
            pdf.savefig(page_with([("Assessments", a_columns, a_rows, (first_width, *[rest] * (len(a_columns) - 1)))],
                                  f"{title}: assessments"))  # fmt: skip
        for fig in figs:
            pdf.savefig(fig)
        info = pdf.infodict()
        info["Title"], info["Creator"] = title, "rehabkit"

    def write(tmp):
        with PdfPages(tmp) as pdf:
            draw(pdf)

    return atomic_write_with(path, write)


def _short(v: str, width: int = 40) -> str:
    text = str(v)
    return text if len(text) <= width else text[: width - 1] + "…"
