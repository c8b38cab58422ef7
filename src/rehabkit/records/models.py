"""The database's tables (SQLAlchemy 2 declarative): therapists, patients and their limits, programme templates,
sessions with their full records, and the audit log.

Every time is UTC, stored as a timezone-aware timestamp. Every quantity is SI, as in the rest of rehabkit (a
limit of 30 degrees is stored as 0.5236 rad); the command line and the console convert at their edges. The
schema is created and changed only by the migrations of :mod:`rehabkit.records.migrations`; a test holds that
the migrations build exactly these tables.
"""

from __future__ import annotations

import datetime as dt
import enum

from sqlalchemy import (
    JSON,
    Date,
    DateTime,
    Enum,
    Float,
    ForeignKey,
    Integer,
    LargeBinary,
    MetaData,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

__all__ = [
    "AffectedSide",
    "AuditEntry",
    "Base",
    "LimitQuantity",
    "Login",
    "Patient",
    "PatientLimit",
    "ProgrammeTemplate",
    "Role",
    "SessionRecord",
    "Therapist",
    "TherapySession",
    "utc_now",
]

#: Constraint names fixed by convention, so that the migrations of both databases name them alike.
NAMING = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utc_now() -> dt.datetime:
    """Now, in UTC, timezone-aware.

    Examples
    --------
    >>> utc_now().tzinfo
    datetime.timezone.utc
    """
    return dt.datetime.now(dt.UTC)


class Base(DeclarativeBase):
    """The declarative base of rehabkit's tables.

    Examples
    --------
    >>> sorted(Base.metadata.tables)[:3]
    ['assessments', 'audit_log', 'logins']
    """

    metadata = MetaData(naming_convention=NAMING)


class Role(enum.StrEnum):
    """What an account may do: a therapist runs sessions and keeps patients; an administrator also manages
    accounts.

    Examples
    --------
    >>> Role("administrator") is Role.ADMINISTRATOR
    True
    """

    THERAPIST = "therapist"
    ADMINISTRATOR = "administrator"


class AffectedSide(enum.StrEnum):
    """The side the therapy is for.

    Examples
    --------
    >>> [s.value for s in AffectedSide]
    ['left', 'right', 'both', 'unknown']
    """

    LEFT = "left"
    RIGHT = "right"
    BOTH = "both"
    UNKNOWN = "unknown"


class LimitQuantity(enum.StrEnum):
    """The per-patient limits: the supervisor's range of motion per anatomical direction, carriage speed and
    interaction load (``SupervisorLimits``). The anatomical names of the ankle thesis's directions (§2.2: its
    *extension* draws the foot up toward the leg, a dorsiflexion; its *flexion* is a plantarflexion).

    Examples
    --------
    >>> LimitQuantity("dorsiflexion").is_angle, LimitQuantity.SPEED.is_angle
    (True, False)
    """

    DORSIFLEXION = "dorsiflexion"  # -psi_x, the thesis's extension
    PLANTARFLEXION = "plantarflexion"  # +psi_x, the thesis's flexion
    ADDUCTION = "adduction"  # +psi_y
    ABDUCTION = "abduction"  # -psi_y
    EVERSION = "eversion"  # +psi_z
    INVERSION = "inversion"  # -psi_z
    SPEED = "speed"  # a carriage's speed, m/s
    INTERACTION_LOAD = "interaction-load"  # the load estimated on a carriage, N

    @property
    def is_angle(self) -> bool:
        """A range-of-motion direction (rad), not a speed or a load."""
        return self not in (LimitQuantity.SPEED, LimitQuantity.INTERACTION_LOAD)


def _enum(kind: type[enum.Enum], name: str) -> Enum:
    """An enum column stored as its values (portable: a VARCHAR with a CHECK on both databases)."""
    return Enum(kind, name=name, native_enum=False, create_constraint=True, length=32,
                values_callable=lambda k: [m.value for m in k])  # fmt: skip


class Therapist(Base):
    """An account: a therapist or an administrator. The password is stored only as its argon2 hash.

    Examples
    --------
    >>> Therapist(username="ana", role=Role.THERAPIST).username
    'ana'
    """

    __tablename__ = "therapists"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    username: Mapped[str] = mapped_column(String(64), unique=True)
    display_name: Mapped[str] = mapped_column(String(200), default="")
    role: Mapped[Role] = mapped_column(_enum(Role, "role"), default=Role.THERAPIST)
    password_hash: Mapped[str | None] = mapped_column(String(200), nullable=True)
    active: Mapped[bool] = mapped_column(default=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class Login(Base):
    """A signed-in console session: the SHA-256 of its cookie's token (the token itself is never stored), its
    CSRF token, and when it began, was last used and ends.

    Examples
    --------
    >>> Login(token_hash="0" * 64, csrf="c", therapist_id=1).therapist_id
    1
    """

    __tablename__ = "logins"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    token_hash: Mapped[str] = mapped_column(String(64), unique=True)
    csrf: Mapped[str] = mapped_column(String(64))
    therapist_id: Mapped[int] = mapped_column(ForeignKey("therapists.id", ondelete="CASCADE"), index=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    last_seen: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    expires_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class Patient(Base):
    """A patient: the clinic's identifier, and optionally a name (so that records can be pseudonymised).

    Examples
    --------
    >>> Patient(identifier="P-0042").name is None
    True
    """

    __tablename__ = "patients"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    identifier: Mapped[str] = mapped_column(String(64), unique=True)
    name: Mapped[str | None] = mapped_column(String(200), nullable=True)
    date_of_birth: Mapped[dt.date | None] = mapped_column(Date, nullable=True)
    affected_side: Mapped[AffectedSide] = mapped_column(_enum(AffectedSide, "affected_side"),
                                                        default=AffectedSide.UNKNOWN)  # fmt: skip
    notes: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("therapists.id", ondelete="SET NULL"), nullable=True)

    limits: Mapped[list[PatientLimit]] = relationship(back_populates="patient", cascade="all, delete-orphan",
                                                      passive_deletes=True)  # fmt: skip
    sessions: Mapped[list[TherapySession]] = relationship(back_populates="patient", cascade="all, delete-orphan",
                                                          passive_deletes=True)  # fmt: skip
    model: Mapped[PatientModelRecord | None] = relationship(back_populates="patient", cascade="all, delete-orphan",
                                                            passive_deletes=True, uselist=False)  # fmt: skip
    assessments: Mapped[list[AssessmentRecord]] = relationship(back_populates="patient",
                                                               cascade="all, delete-orphan",
                                                               passive_deletes=True)  # fmt: skip


class PatientLimit(Base):
    """One of a patient's limits: the hard value (the supervisor stops the session beyond it) and the soft band
    inside it (the programme slows there), SI.

    Examples
    --------
    >>> PatientLimit(quantity=LimitQuantity.SPEED, hard=0.04, soft=0.03).hard
    0.04
    """

    __tablename__ = "patient_limits"
    __table_args__ = (UniqueConstraint("patient_id", "quantity"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    quantity: Mapped[LimitQuantity] = mapped_column(_enum(LimitQuantity, "limit_quantity"))
    hard: Mapped[float] = mapped_column(Float)
    soft: Mapped[float | None] = mapped_column(Float, nullable=True)
    updated_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    updated_by: Mapped[int | None] = mapped_column(ForeignKey("therapists.id", ondelete="SET NULL"), nullable=True)

    patient: Mapped[Patient] = relationship(back_populates="limits")


class ProgrammeTemplate(Base):
    """A named therapy programme, kept for reuse (its TOML, as ``TherapyProgramme.to_toml`` writes it).

    Examples
    --------
    >>> ProgrammeTemplate.__table__.c.name.unique
    True
    """

    __tablename__ = "programme_templates"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    programme_toml: Mapped[str] = mapped_column(Text)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    created_by: Mapped[int | None] = mapped_column(ForeignKey("therapists.id", ondelete="SET NULL"), nullable=True)


class TherapySession(Base):
    """A session that ran: what ran, on what, by whom, how it ended, and its metrics; its record beside it.

    Examples
    --------
    >>> [c.name for c in TherapySession.__table__.c][:4]
    ['id', 'patient_id', 'therapist_id', 'mechanism']
    """

    __tablename__ = "therapy_sessions"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    therapist_id: Mapped[int | None] = mapped_column(ForeignKey("therapists.id", ondelete="SET NULL"), nullable=True)
    mechanism: Mapped[str] = mapped_column(String(32), default="ankle")
    mode: Mapped[int] = mapped_column(Integer)
    programme_toml: Mapped[str | None] = mapped_column(Text, nullable=True)
    geometry: Mapped[str] = mapped_column(String(200))
    plant: Mapped[str] = mapped_column(String(32))  # model, mujoco or device
    device: Mapped[str | None] = mapped_column(String(300), nullable=True)
    started_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True))
    ended_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True))
    outcome: Mapped[str] = mapped_column(String(16))  # completed or stopped
    stop_reason: Mapped[str | None] = mapped_column(String(32), nullable=True)
    stop_category: Mapped[int | None] = mapped_column(Integer, nullable=True)
    metrics: Mapped[dict] = mapped_column(JSON)

    patient: Mapped[Patient] = relationship(back_populates="sessions")
    record: Mapped[SessionRecord] = relationship(back_populates="session", cascade="all, delete-orphan",
                                                 passive_deletes=True, uselist=False)  # fmt: skip


class SessionRecord(Base):
    """A session's full time series: the offline loop's record, one row per tick, every signal (SI), as the
    compressed NumPy archive of :func:`rehabkit.records.sessions.record_bytes`.

    Examples
    --------
    >>> SessionRecord.__table__.c.session_id.primary_key
    True
    """

    __tablename__ = "session_records"

    session_id: Mapped[int] = mapped_column(ForeignKey("therapy_sessions.id", ondelete="CASCADE"),
                                            primary_key=True)  # fmt: skip
    format: Mapped[str] = mapped_column(String(32), default="npz-1")
    rows: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)

    session: Mapped[TherapySession] = relationship(back_populates="record")


class PatientModelRecord(Base):
    """A patient's simulated ankle (:mod:`rehabkit.patient`), its TOML as ``patient_toml`` writes it: the passive
    moment, effort, spasticity and tremor a simulated session or assessment of this patient uses.

    Examples
    --------
    >>> PatientModelRecord.__table__.c.patient_id.primary_key
    True
    """

    __tablename__ = "patient_models"

    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="CASCADE"), primary_key=True)
    patient_toml: Mapped[str] = mapped_column(Text)
    updated_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now)

    patient: Mapped[Patient] = relationship(back_populates="model")


class AssessmentRecord(Base):
    """An assessment of a patient (:mod:`rehabkit.mechanisms.ankle.assessment`): per direction the passive range of
    motion and stiffness, per direction the stretch reflex, as JSON in human units.

    Examples
    --------
    >>> [c.name for c in AssessmentRecord.__table__.c][:3]
    ['id', 'patient_id', 'number']
    """

    __tablename__ = "assessments"
    __table_args__ = (UniqueConstraint("patient_id", "number"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    patient_id: Mapped[int] = mapped_column(ForeignKey("patients.id", ondelete="CASCADE"), index=True)
    number: Mapped[int] = mapped_column(Integer)
    performed_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True))
    mode: Mapped[int] = mapped_column(Integer)
    plant: Mapped[str] = mapped_column(String(32))  # model, mujoco or device
    simulated: Mapped[str | None] = mapped_column(String(200), nullable=True)  # the simulated patient's name
    results: Mapped[dict] = mapped_column(JSON)

    patient: Mapped[Patient] = relationship(back_populates="assessments")


class AuditEntry(Base):
    """Who changed what, when: one row per change of a patient, a limit, a session or an account, with the
    values before and after (JSON).

    Examples
    --------
    >>> AuditEntry(actor="ana", action="update", entity="limit", entity_id="P-1/speed").entity
    'limit'
    """

    __tablename__ = "audit_log"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utc_now, index=True)
    actor: Mapped[str] = mapped_column(String(64))
    action: Mapped[str] = mapped_column(String(32))  # create, update, delete, login, ...
    entity: Mapped[str] = mapped_column(String(32))  # patient, limit, session, therapist, template
    entity_id: Mapped[str] = mapped_column(String(64))
    patient_id: Mapped[int | None] = mapped_column(Integer, nullable=True, index=True)  # kept after a deletion
    before: Mapped[dict | None] = mapped_column(JSON, nullable=True)
    after: Mapped[dict | None] = mapped_column(JSON, nullable=True)
