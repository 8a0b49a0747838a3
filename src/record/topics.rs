//! The schema registry: the one table of every MCAP topic swinglab publishes ([`TOPICS`]), its
//! schema name, its fields, their JSON types and a doc line each (with the unit). The JSON
//! Schemas written to the file ([`schema_for`]), the writer's check of every message ([`check`])
//! and the README's topic table ([`markdown_table`], tested against the README) are all generated
//! from it, so they cannot drift apart. What is published for which event is decided in one
//! place, the encoder ([`crate::session::encode`]).
//!
//! - Messages are JSON objects (`json` message encoding); schemas are JSON Schema 2020-12 object
//!   schemas (`jsonschema` schema encoding) with `$schema`, `$id`, `required` and
//!   `additionalProperties: false` at every level: a field the program writes and the table
//!   does not declare is refused by [`check`] (the writer calls it for every message).
//! - Schema names: `swinglab.<topic path>` (e.g. `swinglab.hitter.hit`), except the topics in
//!   Foxglove's well-known schemas (`foxglove.Log`, `foxglove.FrameTransforms`,
//!   `foxglove.SceneUpdate`): those have Foxglove's names and field layout (timestamps as
//!   `{sec, nsec}`, enums as integers), so Foxglove's Log and 3D panels show them.
//! - Every property schema has one plain `type` (or, for Foxglove's integer enums, a `oneOf` of
//!   `const`s): Foxglove's JSON Schema parser accepts nothing else (no type unions, no objects
//!   without `properties`). A value that may be missing (no fit yet, not measured) is an
//!   optional field, absent when there is no value, never `null`.
//! - Non-finite numbers cannot be JSON: serde_json writes NaN and ±∞ as `null`. [`check`]
//!   accepts `null` where a number is declared (so a NaN never costs the recording), but the
//!   schemas say `number`: a strict validator flags it, as it should (a NaN result is a defect
//!   upstream). Real sessions have none (tested).

use serde_json::{Map, Value, json};

/// Version of the message layout below. Bump it whenever a field changes meaning, is removed or
/// becomes required. A reader meeting another version reports it instead of misreading the file.
/// 2: session time axis, per-sample topics, raw rig frames, Foxglove schemas, strict schemas,
/// `seed` as a string.
pub const SCHEMA_VERSION: u32 = 2;

/// The schema encoding of every channel.
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// The message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// The JSON Schema dialect of every schema.
pub const JSON_SCHEMA_DIALECT: &str = "https://json-schema.org/draft/2020-12/schema";

/// The JSON type of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldType {
    /// A JSON number (f64); see the module docs for non-finite values.
    Number,
    /// A non-negative JSON integer.
    Integer,
    /// A non-negative integer below 10⁹ (the `nsec` of a Foxglove time).
    Nanos,
    Bool,
    /// A JSON string.
    String,
    /// A string, one of these.
    Enum(&'static [&'static str]),
    /// Exactly this string (the `type` of a rig frame).
    Const(&'static str),
    /// An integer, one of these values (name, value): a Foxglove enum.
    IntEnum(&'static [(&'static str, u64)]),
    /// An array of numbers.
    NumberArray,
    /// An array of strings.
    StringArray,
    /// An array of exactly four numbers (the cubic's coefficients ζ1..ζ4).
    Coefficients,
    /// An array of exactly two numbers, [min, max].
    Range,
    /// An object with these fields.
    Object(&'static [Field]),
    /// An array of objects with these fields.
    ObjectArray(&'static [Field]),
    /// An object of sample arrays keyed by channel name: these channels declared, others (a
    /// network rig's extra channels) allowed, each an array of numbers.
    Channels(&'static [&'static str]),
    /// A field of a Foxglove schema swinglab does not use: always an empty array (the name is
    /// Foxglove's item type, for the docs).
    Unused(&'static str),
}

/// One field of a message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    pub name: &'static str,
    pub ty: FieldType,
    pub doc: &'static str,
    /// Absent when there is no value (the doc says when).
    pub optional: bool,
}

/// One topic: its name, its schema's name, what it carries, and its fields.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Topic {
    pub name: &'static str,
    /// The MCAP schema name (`swinglab.…`, or a Foxglove well-known schema).
    pub schema: &'static str,
    pub doc: &'static str,
    /// Large messages (sampled signals, spectra, trajectories, raw rig frames): the reader
    /// indexes them and decodes them only on request, so a 10 000-hit file opens quickly.
    pub bulky: bool,
    /// One message per sample (hundreds per hit or throw): for plotting against time; the same
    /// numbers are in the topic's array message. Readers that summarise a session can skip them.
    pub per_sample: bool,
    pub fields: &'static [Field],
}

const fn f(name: &'static str, ty: FieldType, doc: &'static str) -> Field {
    Field {
        name,
        ty,
        doc,
        optional: false,
    }
}

/// An optional field (absent when there is no value).
const fn opt(name: &'static str, ty: FieldType, doc: &'static str) -> Field {
    Field {
        name,
        ty,
        doc,
        optional: true,
    }
}

use FieldType::{
    Bool, Channels, Coefficients, Const, Enum, IntEnum, Integer, Nanos, Number, NumberArray,
    Object, ObjectArray, Range, String as Str, StringArray, Unused,
};

// ---------------------------------------------------------------------------------------------
// Enumerations

/// The shells that give commands ([`crate::session::Engine::set_source`]).
pub const COMMAND_SOURCES: &[&str] = &["script", "tui", "replay"];
/// The engine's event names ([`crate::session::Event::name`]) that reach `/event`.
pub const EVENT_NAMES: &[&str] = &[
    "command",
    "session",
    "param",
    "reset",
    "hit",
    "refit",
    "stopped",
    "solve_started",
    "solved",
    "pitched",
    "thrown",
    "rig",
    "motion_started",
    "motion_halted",
    "notice",
];
/// `foxglove.LogLevel`.
pub const LOG_LEVELS: &[(&str, u64)] = &[
    ("UNKNOWN", 0),
    ("DEBUG", 1),
    ("INFO", 2),
    ("WARNING", 3),
    ("ERROR", 4),
    ("FATAL", 5),
];
/// `foxglove.SceneEntityDeletionType`.
pub const DELETION_TYPES: &[(&str, u64)] = &[("MATCHING_ID", 0), ("ALL", 1)];
/// `foxglove.LineType`.
pub const LINE_TYPES: &[(&str, u64)] = &[("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)];
/// The limits of a pitch solution or throw (`pitch::Margin::name`).
pub const MARGIN_NAMES: &[&str] = &["qm_dot", "power", "tau", "tau_rate", "spring_range"];
/// The tracked channels of a throw (`session::pitcher::Tracking::name`).
pub const TRACKING_NAMES: &[&str] = &[
    "torque",
    "motor speed",
    "power",
    "shoulder angle q1",
    "elbow angle q2",
];
/// Their units, as `/pitcher/throw`'s tracking `unit` enum.
pub const TRACKING_UNITS: &[&str] = &["N·m", "rad/s", "W", "rad"];
/// The sampled channels of the rig protocol (`rig::protocol::channels`).
pub const RIG_CHANNELS: &[&str] = &[
    "torque_nm",
    "angle_rad",
    "motor_angle_rad",
    "motor_speed_rad_s",
    "link1_angle_rad",
    "link2_angle_rad",
    "link1_rate_rad_s",
    "link2_rate_rad_s",
];

// ---------------------------------------------------------------------------------------------
// Foxglove's well-known schemas (field names, types and enum values as Foxglove defines them)

const TIME_FIELDS: &[Field] = &[
    f("sec", Integer, "whole seconds of session time, s"),
    f("nsec", Nanos, "nanoseconds within the second, ns"),
];
const DURATION_FIELDS: &[Field] = &[
    f("sec", Integer, "whole seconds, s"),
    f("nsec", Nanos, "nanoseconds within the second, ns"),
];
const VECTOR3_FIELDS: &[Field] = &[
    f("x", Number, "x, m"),
    f("y", Number, "y, m"),
    f("z", Number, "z, m"),
];
const QUATERNION_FIELDS: &[Field] = &[
    f("x", Number, "x (unit quaternion)"),
    f("y", Number, "y"),
    f("z", Number, "z"),
    f("w", Number, "w"),
];
const POSE_FIELDS: &[Field] = &[
    f(
        "position",
        Object(VECTOR3_FIELDS),
        "position in the entity's frame, m",
    ),
    f(
        "orientation",
        Object(QUATERNION_FIELDS),
        "orientation in the entity's frame",
    ),
];
const COLOR_FIELDS: &[Field] = &[
    f("r", Number, "red, 0..1"),
    f("g", Number, "green, 0..1"),
    f("b", Number, "blue, 0..1"),
    f("a", Number, "alpha (opacity), 0..1"),
];
const KEY_VALUE_FIELDS: &[Field] = &[f("key", Str, "key"), f("value", Str, "value")];
const LINE_FIELDS: &[Field] = &[
    f(
        "type",
        IntEnum(LINE_TYPES),
        "foxglove.LineType: 0 LINE_STRIP (swinglab draws strips)",
    ),
    f("pose", Object(POSE_FIELDS), "origin of the points"),
    f("thickness", Number, "line thickness, m"),
    f(
        "scale_invariant",
        Bool,
        "false: `thickness` in metres, not pixels",
    ),
    f(
        "points",
        ObjectArray(VECTOR3_FIELDS),
        "points along the line, m",
    ),
    f("color", Object(COLOR_FIELDS), "colour of the whole line"),
    f(
        "colors",
        Unused("foxglove.Color"),
        "per-point colours (unused)",
    ),
    f("indices", Unused("uint32"), "point indices (unused)"),
];
const SPHERE_FIELDS: &[Field] = &[
    f("pose", Object(POSE_FIELDS), "centre of the sphere"),
    f(
        "size",
        Object(VECTOR3_FIELDS),
        "diameter along each axis, m",
    ),
    f("color", Object(COLOR_FIELDS), "colour"),
];
const TEXT_FIELDS: &[Field] = &[
    f("pose", Object(POSE_FIELDS), "position of the label"),
    f("billboard", Bool, "true: the text faces the camera"),
    f("font_size", Number, "height of a line of text, m"),
    f(
        "scale_invariant",
        Bool,
        "false: `font_size` in metres, not pixels",
    ),
    f("color", Object(COLOR_FIELDS), "colour"),
    f("text", Str, "the label"),
];
const SCENE_ENTITY_FIELDS: &[Field] = &[
    f(
        "timestamp",
        Object(TIME_FIELDS),
        "session time of the entity (= the message's log time)",
    ),
    f(
        "frame_id",
        Str,
        "frame it is drawn in: `shoulder`, `upper_arm`, `forearm`, `ball`",
    ),
    f(
        "id",
        Str,
        "entity name; a later entity with the same id replaces it",
    ),
    f(
        "lifetime",
        Object(DURATION_FIELDS),
        "how long it is shown; 0 = until replaced",
    ),
    f(
        "frame_locked",
        Bool,
        "true: follows its frame as /pitcher/arm moves it",
    ),
    f(
        "metadata",
        ObjectArray(KEY_VALUE_FIELDS),
        "what the entity shows (`what`: plan / measured / model)",
    ),
    f("arrows", Unused("foxglove.ArrowPrimitive"), "unused"),
    f("cubes", Unused("foxglove.CubePrimitive"), "unused"),
    f("spheres", ObjectArray(SPHERE_FIELDS), "the ball"),
    f("cylinders", Unused("foxglove.CylinderPrimitive"), "unused"),
    f(
        "lines",
        ObjectArray(LINE_FIELDS),
        "links, flight paths, ground",
    ),
    f(
        "triangles",
        Unused("foxglove.TriangleListPrimitive"),
        "unused",
    ),
    f("texts", ObjectArray(TEXT_FIELDS), "landing labels"),
    f("models", Unused("foxglove.ModelPrimitive"), "unused"),
];
const DELETION_FIELDS: &[Field] = &[
    f(
        "timestamp",
        Object(TIME_FIELDS),
        "entities older than this are deleted (= the log time)",
    ),
    f(
        "type",
        IntEnum(DELETION_TYPES),
        "foxglove.SceneEntityDeletionType: 0 MATCHING_ID",
    ),
    f("id", Str, "the entity to delete"),
];
const FRAME_TRANSFORM_FIELDS: &[Field] = &[
    f(
        "timestamp",
        Object(TIME_FIELDS),
        "session time of the pose (= the message's log time)",
    ),
    f("parent_frame_id", Str, "parent frame"),
    f("child_frame_id", Str, "child frame"),
    f(
        "translation",
        Object(VECTOR3_FIELDS),
        "child origin in the parent frame, m",
    ),
    f(
        "rotation",
        Object(QUATERNION_FIELDS),
        "child orientation in the parent frame",
    ),
];

// ---------------------------------------------------------------------------------------------
// The rig protocol's frames, as received (declared consistently with `rig::protocol`)

const RIG_LIMIT_FIELDS: &[Field] = &[
    opt(
        "impact_p_m",
        Range,
        "hitter: reachable impact points [min, max] from the handle end, m",
    ),
    opt(
        "joint_velocity_rad_s",
        Number,
        "hitter: largest joint velocity, rad/s",
    ),
    opt("torque_nm", Number, "largest |torque|, N·m"),
    opt(
        "torque_rate_nm_per_s",
        Number,
        "pitcher: largest torque rate, N·m/s",
    ),
    opt(
        "motor_speed_rad_s",
        Number,
        "pitcher: largest motor speed, rad/s",
    ),
    opt(
        "throw_duration_s",
        Number,
        "pitcher: longest torque profile, s",
    ),
    opt("dt_s", Range, "pitcher: accepted torque step [min, max], s"),
];
const RIG_HELLO_FIELDS: &[Field] = &[
    f("type", Const("hello"), "frame type"),
    f("protocol", Integer, "rig protocol version"),
    f("name", Str, "the rig's name"),
    f("kind", Enum(&["hitter", "pitcher"]), "experiment it serves"),
    f("simulated", Bool, "true for a simulation"),
    f("sensor_rate_hz", Number, "rate of the sampled channels, Hz"),
    f(
        "limits",
        Object(RIG_LIMIT_FIELDS),
        "the limits it accepts (fields of the other kind absent)",
    ),
    f(
        "measures",
        StringArray,
        "channel names of its results (`rig::protocol::channels`)",
    ),
    f(
        "time_s",
        Number,
        "the rig's clock at its hello, s (its own origin)",
    ),
    f("heartbeat_period_s", Number, "heartbeat period, s"),
];
const SWING_RESULT_FIELDS: &[Field] = &[
    f("t0_s", Number, "rig time of the first sample, s"),
    f("rate_hz", Number, "sample rate, Hz"),
    f("impact_time_s", Number, "rig time of the ball contact, s"),
    f("torque_nm", NumberArray, "end-effector torque samples, N·m"),
    f("angle_rad", NumberArray, "joint angle samples, rad"),
    opt(
        "ball_speed_mps",
        Number,
        "ball exit speed (motion capture), m/s; absent: not measured",
    ),
];
const THROW_RESULT_FIELDS: &[Field] = &[
    f(
        "t0_s",
        Number,
        "rig time of the first sample (the throw's start), s",
    ),
    f("rate_hz", Number, "sample rate, Hz"),
    f("torque_nm", NumberArray, "applied motor torque, N·m"),
    f("motor_angle_rad", NumberArray, "motor angle qm, rad"),
    f("motor_speed_rad_s", NumberArray, "motor speed q̇m, rad/s"),
    f("link1_angle_rad", NumberArray, "shoulder angle q1, rad"),
    f("link2_angle_rad", NumberArray, "elbow angle q2, rad"),
    f("link1_rate_rad_s", NumberArray, "q̇1, rad/s"),
    f("link2_rate_rad_s", NumberArray, "q̇2, rad/s"),
    opt(
        "release_time_s",
        Number,
        "rig time of the release, s; absent: never released",
    ),
    opt(
        "distance_m",
        Number,
        "measured throw distance, m; absent: not measured",
    ),
];

// ---------------------------------------------------------------------------------------------
// swinglab's own objects

const MARGIN_FIELDS: &[Field] = &[
    f("name", Enum(MARGIN_NAMES), "the limit"),
    f("limit", Number, "its value (SI: rad/s, W, N·m, N·m/s, rad)"),
    f("peak", Number, "peak of the constrained quantity (SI)"),
    f("margin", Number, "limit − peak (negative: violated)"),
    f(
        "worst_time_s",
        Number,
        "time of the peak from the throw's start, s",
    ),
];
const TRACKING_FIELDS: &[Field] = &[
    f("name", Enum(TRACKING_NAMES), "the channel"),
    f("unit", Enum(TRACKING_UNITS), "its unit"),
    f(
        "rms",
        Number,
        "RMS of measured − planned up to the planned release",
    ),
    f("max_abs", Number, "largest |measured − planned|"),
];

/// The pitcher's sampled channels, planned and measured (one message per sample, or arrays).
macro_rules! arm_channels {
    ($kind:literal, $t:expr) => {
        [
            f("tau_nm", $t, concat!($kind, " motor torque τ, N·m")),
            f("qm_rad", $t, concat!($kind, " motor angle qm, rad")),
            f("qm_dot_rad_s", $t, concat!($kind, " motor speed q̇m, rad/s")),
            f("q1_rad", $t, concat!($kind, " shoulder angle q1, rad")),
            f("q2_rad", $t, concat!($kind, " elbow angle q2, rad")),
            f("q1_dot_rad_s", $t, concat!($kind, " q̇1, rad/s")),
            f("q2_dot_rad_s", $t, concat!($kind, " q̇2, rad/s")),
            f("power_w", $t, concat!($kind, " motor power τ·q̇m, W")),
        ]
    };
}

const PLANNED_CHANNELS: [Field; 8] = arm_channels!("planned", Number);
const MEASURED_CHANNELS: [Field; 8] = arm_channels!("measured", Number);
const MEASURED_ARRAYS: [Field; 8] = arm_channels!("measured", NumberArray);

const fn cat<const A: usize, const B: usize, const N: usize>(
    a: [Field; A],
    b: [Field; B],
) -> [Field; N] {
    let filler = f("", Number, "");
    let mut out = [filler; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

const PLANNED_FIELDS: [Field; 11] = cat(
    [f("throw", Integer, "throw number, from 1")],
    cat::<8, 2, 10>(
        PLANNED_CHANNELS,
        [
            f(
                "ball_x_m",
                Number,
                "planned ball x in the arm's plane (shoulder at 0; the throw goes to −x), m",
            ),
            f(
                "ball_y_m",
                Number,
                "planned ball height above the shoulder, m",
            ),
        ],
    ),
);
const MEASURED_FIELDS: [Field; 9] = cat(
    [f("throw", Integer, "throw number, from 1")],
    MEASURED_CHANNELS,
);
const THROW_SIGNAL_FIELDS: [Field; 12] = cat(
    [
        f("throw", Integer, "throw number, from 1"),
        f("rate_hz", Number, "sample rate, Hz"),
        f(
            "t0_ns",
            Integer,
            "session time of the first sample (the throw's start), ns",
        ),
        f(
            "t_s",
            NumberArray,
            "time of each sample from the throw's start, s",
        ),
    ],
    MEASURED_ARRAYS,
);

/// Every topic swinglab writes, in the order of the README table.
pub const TOPICS: &[Topic] = &[
    Topic {
        name: "/session",
        schema: "swinglab.session",
        doc: "Session header: written when a profile is selected and again when the seed or the \
              rig changes; also stored as MCAP metadata `swinglab.session` and the profile as an \
              attachment (`application/toml`).",
        bulky: false,
        per_sample: false,
        fields: &[
            f("tool_version", Str, "swinglab version that wrote the file"),
            f(
                "schema_version",
                Integer,
                "version of this topic table (`record::topics::SCHEMA_VERSION`)",
            ),
            f(
                "seed",
                Str,
                "seed of the session's random stream, decimal (a string: exact beyond 2⁵³)",
            ),
            f("profile_kind", Enum(&["bat", "pitcher"]), "kind of profile"),
            f("profile_name", Str, "the profile's `name` key"),
            f(
                "profile_stem",
                Str,
                "the profile file's stem, e.g. `wood-rod` (default file names use it)",
            ),
            f("profile_path", Str, "the profile file that was read"),
            f(
                "profile_text",
                Str,
                "the profile's TOML text, exactly as read",
            ),
            f(
                "rig_address",
                Str,
                "where the rig is: `in process` (simulated), a network address, or `none`",
            ),
            opt(
                "rig",
                Object(RIG_HELLO_FIELDS),
                "the rig's `hello` frame, as received; absent while no rig has greeted",
            ),
            opt(
                "wall_start_utc",
                Str,
                "wall-clock start of the session, UTC, RFC 3339 (log times are session time)",
            ),
        ],
    },
    Topic {
        name: "/command",
        schema: "swinglab.command",
        doc: "Each command as given, in script syntax, so a session can be replayed.",
        bulky: false,
        per_sample: false,
        fields: &[
            f("line", Str, "the command in script syntax, e.g. `swing 3`"),
            f(
                "source",
                Enum(COMMAND_SOURCES),
                "who gave it: a script, the console, a replay",
            ),
        ],
    },
    Topic {
        name: "/event",
        schema: "foxglove.Log",
        doc: "The session's log, one line per event (commands, hits, solves, throws, rig, \
              notices), for Foxglove's Log panel.",
        bulky: false,
        per_sample: false,
        fields: &[
            f(
                "timestamp",
                Object(TIME_FIELDS),
                "session time (= the log time)",
            ),
            f(
                "level",
                IntEnum(LOG_LEVELS),
                "foxglove.LogLevel: 1 DEBUG (commands, motion starts), 2 INFO, 3 WARNING, 4 ERROR",
            ),
            f("message", Str, "the event as the console prints it"),
            f("name", Enum(EVENT_NAMES), "the event's name"),
        ],
    },
    Topic {
        name: "/hitter/hit",
        schema: "swinglab.hitter.hit",
        doc: "One hit of the sweet-spot search (hitting paper Sec. IV), with the fit after it; \
              log time = the end of the swing.",
        bulky: false,
        per_sample: false,
        fields: &[
            f("swing", Integer, "swing number, from 1"),
            f("x_m", Number, "impact coordinate on the reachable range, m"),
            f(
                "p_m",
                Number,
                "impact point measured from the handle end, m",
            ),
            f(
                "joint_velocity_rad_s",
                Number,
                "joint velocity of the swing (constant input energy, eq. 32–36), rad/s",
            ),
            f("jerk", Number, "raw jerk feature (eq. 29), rad²/s⁶"),
            f(
                "jerk_normalised",
                Number,
                "jerk divided by the first hit's since the last reset (used in the cost)",
            ),
            f("tau_ratio", Number, "τ_ratio feature (eq. 31), 1"),
            f("tau_total", Number, "τ_total feature (eq. 30), N²·m²"),
            f(
                "cost",
                Number,
                "cost H of eq. 37 with the α and cost form in force at the hit (`inverse`, the \
                 default: α·Jerk_n + τ₁/τ_ratio; `paper`: α·Jerk_n − τ_ratio)",
            ),
            opt(
                "ball_speed_mps",
                Number,
                "ball exit speed as the rig measured it, m/s; absent: not measured",
            ),
            f(
                "bat_speed_mps",
                Number,
                "bat speed at the impact point, m/s",
            ),
            opt(
                "coefficients",
                Coefficients,
                "cubic fit ζ1..ζ4 after this hit (eq. 38, x in m); absent before the first fit",
            ),
            opt(
                "x_min_m",
                Number,
                "minimum of the fit on the range, m; absent before the first fit",
            ),
            opt(
                "p_min_m",
                Number,
                "sweet-spot estimate from the handle end, m; absent before the first fit",
            ),
            f("next_x_m", Number, "impact coordinate of the next swing, m"),
            f(
                "cutoff_hz",
                Number,
                "cut-off c splitting the torque for τ_ratio (eq. 31), Hz",
            ),
            f(
                "motion_id",
                Integer,
                "the rig motion's id (its /rig frames)",
            ),
            f("rig", Str, "the rig's name"),
            f(
                "motion_start_ns",
                Integer,
                "session time the swing started, ns",
            ),
            f("motion_end_ns", Integer, "session time the swing ended, ns"),
            opt(
                "contact_ns",
                Integer,
                "session time of the ball contact, ns",
            ),
        ],
    },
    Topic {
        name: "/hitter/sample",
        schema: "swinglab.hitter.sample",
        doc: "One sample of a hit's torque and joint angle, at its own session time.",
        bulky: true,
        per_sample: true,
        fields: &[
            f("swing", Integer, "swing number"),
            f("torque_nm", Number, "end-effector torque, N·m"),
            f("angle_rad", Number, "joint angle, rad"),
        ],
    },
    Topic {
        name: "/hitter/signal",
        schema: "swinglab.hitter.signal",
        doc: "The sampled end-effector torque and joint angle of one hit, as arrays (with their \
              time array, for XY plots); log time = the end of the swing.",
        bulky: true,
        per_sample: false,
        fields: &[
            f("swing", Integer, "swing number"),
            f("rate_hz", Number, "sample rate, Hz"),
            f(
                "t0_s",
                Number,
                "time of the first sample from the ball contact, s",
            ),
            f("t0_ns", Integer, "session time of the first sample, ns"),
            f(
                "t_s",
                NumberArray,
                "time of each sample from the ball contact, s",
            ),
            f("torque_nm", NumberArray, "torque samples, N·m"),
            f("angle_rad", NumberArray, "joint angle samples, rad"),
        ],
    },
    Topic {
        name: "/hitter/spectrum",
        schema: "swinglab.hitter.spectrum",
        doc: "Power spectrum of one hit's torque, with the bat's modes and the filter cut-off.",
        bulky: true,
        per_sample: false,
        fields: &[
            f("swing", Integer, "swing number"),
            f("freq_hz", NumberArray, "frequency bins, Hz"),
            f(
                "power",
                NumberArray,
                "one-sided power spectral density (Hann window), (N·m)²/Hz",
            ),
            f(
                "modal_frequencies_hz",
                NumberArray,
                "natural frequencies of the bat model, Hz",
            ),
            f(
                "cutoff_hz",
                Number,
                "cut-off c splitting the torque for τ_ratio (eq. 31), Hz",
            ),
        ],
    },
    Topic {
        name: "/hitter/fit",
        schema: "swinglab.hitter.fit",
        doc: "The cubic cost model fitted after a hit, or re-made when α or the cost form \
              changed (`refit`), and the next planned hit; from the hit that brings the third \
              distinct impact position on (before it the cubic has no minimum worth calling an \
              estimate).",
        bulky: false,
        per_sample: false,
        fields: &[
            f("after_swing", Integer, "number of hits in the fit"),
            f(
                "coefficients",
                Coefficients,
                "ζ1..ζ4 of the cubic (eq. 38, x in m)",
            ),
            f("x_min_m", Number, "minimum of the cubic on the range, m"),
            f(
                "p_min_m",
                Number,
                "sweet-spot estimate from the handle end, m",
            ),
            f("next_x_m", Number, "impact coordinate of the next swing, m"),
            f(
                "refit",
                Bool,
                "true: re-made after α or the cost form changed (no new hit)",
            ),
            opt(
                "costs",
                NumberArray,
                "refits only: the cost H of every hit with the new settings",
            ),
        ],
    },
    Topic {
        name: "/pitcher/iterate",
        schema: "swinglab.pitcher.iterate",
        doc: "One iteration of the pitching optimiser (iterations take no session time: all of \
              a solve's share its log time; plot them against `iteration`).",
        bulky: false,
        per_sample: false,
        fields: &[
            f("iteration", Integer, "iteration number, from 1"),
            f(
                "objective",
                Number,
                "objective value (−distance + barrier), m",
            ),
            f("distance_m", Number, "throw distance of the iterate, m"),
            f(
                "constraint_violation",
                Number,
                "largest normalised constraint violation, 1",
            ),
            f("step_size", Number, "step length taken, 1"),
            f("forward_passes", Integer, "forward simulations so far"),
            f("adjoint_passes", Integer, "adjoint passes so far"),
            f("mu", Number, "barrier parameter μ, 1"),
            f("kkt_error", Number, "KKT error (stationarity), 1"),
        ],
    },
    Topic {
        name: "/pitcher/trajectory",
        schema: "swinglab.pitcher.trajectory",
        doc: "A solution (`solve`, `step`, `pitch`): the simulated throw up to the release as \
              arrays with their time grid, and its summary. A solution takes no session time: no \
              per-sample messages (a `throw` has them).",
        bulky: true,
        per_sample: false,
        fields: &[
            f(
                "status",
                Str,
                "how the optimiser ended: `converged`, `continue` (after `step`), `stopped: …`, \
                 or `pitched` (a `pitch`)",
            ),
            f("converged", Bool, "true: the optimiser converged"),
            f("iterations", Integer, "optimiser iterations"),
            f("t_s", NumberArray, "time grid from the throw's start, s"),
            f("tau", NumberArray, "motor torque, N·m"),
            f("qm_dot", NumberArray, "motor speed q̇m, rad/s"),
            f("power", NumberArray, "motor power τ·q̇m, W"),
            f("q1", NumberArray, "shoulder angle q1, rad"),
            f("q2", NumberArray, "elbow angle q2, rad"),
            f("qm", NumberArray, "motor angle qm, rad"),
            f("q1_dot", NumberArray, "q̇1, rad/s"),
            f("q2_dot", NumberArray, "q̇2, rad/s"),
            f(
                "ball_x_m",
                NumberArray,
                "ball x (shoulder at 0; the throw goes to −x), m",
            ),
            f("ball_y_m", NumberArray, "ball height above the shoulder, m"),
            f("distance_m", Number, "throw distance, m"),
            f("t_r_s", Number, "release time, s"),
            f("x_r_m", Number, "release line x_r, m"),
            f("release_speed_mps", Number, "release speed, m/s"),
            f("release_angle_deg", Number, "release angle, degrees"),
            f("max_qm_dot_rad_s", Number, "peak motor speed, rad/s"),
            f("max_tau_nm", Number, "peak torque, N·m"),
            f("max_power_w", Number, "peak power, W"),
            f(
                "warnings",
                StringArray,
                "what the optimiser or the check of the limits reported",
            ),
        ],
    },
    Topic {
        name: "/pitcher/margins",
        schema: "swinglab.pitcher.margins",
        doc: "Margin of every limit for the current solution.",
        bulky: false,
        per_sample: false,
        fields: &[f(
            "margins",
            ObjectArray(MARGIN_FIELDS),
            "one entry per limit",
        )],
    },
    Topic {
        name: "/pitcher/throw",
        schema: "swinglab.pitcher.throw",
        doc: "A throw executed on the rig: planned against measured; log time = the end of the \
              motion (the landing, for the simulated rig).",
        bulky: false,
        per_sample: false,
        fields: &[
            f("throw", Integer, "throw number, from 1"),
            f(
                "motion_id",
                Integer,
                "the rig motion's id (its /rig frames)",
            ),
            f("rig", Str, "the rig's name"),
            f("rate_hz", Number, "measured sample rate, Hz"),
            f("planned_distance_m", Number, "distance of the plan, m"),
            f(
                "planned_release_time_s",
                Number,
                "release time of the plan from the throw's start, s",
            ),
            opt(
                "distance_m",
                Number,
                "measured distance, m; absent: not measured",
            ),
            opt(
                "release_time_s",
                Number,
                "measured release from the throw's start, s; absent: not released",
            ),
            f(
                "motion_start_ns",
                Integer,
                "session time the throw started, ns",
            ),
            f("motion_end_ns", Integer, "session time it ended, ns"),
            opt(
                "release_ns",
                Integer,
                "session time of the measured release, ns",
            ),
            f(
                "tracking",
                ObjectArray(TRACKING_FIELDS),
                "tracking error per channel",
            ),
            f(
                "margins",
                ObjectArray(MARGIN_FIELDS),
                "the limits checked on the measured motion up to the measured release",
            ),
        ],
    },
    Topic {
        name: "/pitcher/throw_signal",
        schema: "swinglab.pitcher.throw_signal",
        doc: "A throw's measured channels as arrays with their time array; log time = the end \
              of the motion.",
        bulky: true,
        per_sample: false,
        fields: &THROW_SIGNAL_FIELDS,
    },
    Topic {
        name: "/pitcher/planned",
        schema: "swinglab.pitcher.planned",
        doc: "One sample of the plan a throw executes, at its session time (the throw's start + \
              its time on the plan's grid), up to the planned release.",
        bulky: true,
        per_sample: true,
        fields: &PLANNED_FIELDS,
    },
    Topic {
        name: "/pitcher/measured",
        schema: "swinglab.pitcher.measured",
        doc: "One measured sample of a throw, at its own session time.",
        bulky: true,
        per_sample: true,
        fields: &MEASURED_FIELDS,
    },
    Topic {
        name: "/pitcher/arm",
        schema: "foxglove.FrameTransforms",
        doc: "The pitching arm's frames for Foxglove's 3D panel: `world` → `shoulder` (the arm's \
              plane upright) → `upper_arm` (q1) → `forearm` (l1, q2) → `hand` (l2), and \
              `shoulder` → `ball` (in the hand, then in flight). A throw: at every measured \
              sample, then the ball's flight (eq. 4–7 from the measured release) until the \
              landing; a solution: its release pose at its time.",
        bulky: false,
        per_sample: true,
        fields: &[f(
            "transforms",
            ObjectArray(FRAME_TRANSFORM_FIELDS),
            "one transform per frame",
        )],
    },
    Topic {
        name: "/pitcher/scene",
        schema: "foxglove.SceneUpdate",
        doc: "What Foxglove's 3D panel draws on the arm's frames: the links, the ball, the \
              planned (and measured) flight path, the ground and the landing marks; at a throw's \
              start and at a solution's time.",
        bulky: true,
        per_sample: false,
        fields: &[
            f(
                "deletions",
                ObjectArray(DELETION_FIELDS),
                "entities removed (a solution removes the last throw's measured flight; others \
                 are replaced by id)",
            ),
            f("entities", ObjectArray(SCENE_ENTITY_FIELDS), "the entities"),
        ],
    },
    Topic {
        name: "/rig/result",
        schema: "swinglab.rig.result",
        doc: "The rig's `result` frame of every motion, as received (rig protocol): review can \
              recompute every feature from it; log time = the end of the motion.",
        bulky: true,
        per_sample: false,
        fields: &[
            f("type", Const("result"), "frame type"),
            f("id", Integer, "motion id"),
            f("time_s", Number, "rig time the motion ended, s"),
            opt(
                "swing",
                Object(SWING_RESULT_FIELDS),
                "a swing's measurements (absent for a throw)",
            ),
            opt(
                "throw",
                Object(THROW_RESULT_FIELDS),
                "a throw's measurements (absent for a swing)",
            ),
        ],
    },
    Topic {
        name: "/rig/samples",
        schema: "swinglab.rig.samples",
        doc: "The `samples` preview frames the rig streamed during a motion, as received (also \
              of a motion lost or stopped before its result); log time = their first sample's \
              session time.",
        bulky: true,
        per_sample: false,
        fields: &[
            f("type", Const("samples"), "frame type"),
            f("id", Integer, "motion id"),
            f("t0_s", Number, "rig time of the first sample, s"),
            f("rate_hz", Number, "sample rate, Hz"),
            f(
                "channels",
                Channels(RIG_CHANNELS),
                "sample arrays by channel name (`rig::protocol::channels`; SI units in the name)",
            ),
        ],
    },
];

/// The topic's entry in [`TOPICS`].
pub fn topic(name: &str) -> Option<&'static Topic> {
    TOPICS.iter().find(|t| t.name == name)
}

/// Schema name written to the MCAP schema record, e.g. `swinglab.hitter.hit` or
/// `foxglove.Log`; for an unknown topic, `swinglab.` + the topic without slashes.
pub fn schema_name(topic_name: &str) -> String {
    match topic(topic_name) {
        Some(t) => t.schema.to_string(),
        None => {
            let parts: Vec<&str> = topic_name.split('/').filter(|s| !s.is_empty()).collect();
            format!("swinglab.{}", parts.join("."))
        }
    }
}

/// The schema's `$id`: a URN naming the schema and its version (an identifier, not a link).
pub fn schema_id(t: &Topic) -> String {
    format!("urn:swinglab:schema:v{SCHEMA_VERSION}:{}", t.schema)
}

fn field_schema(field: &Field) -> Value {
    let mut v = match field.ty {
        Number => json!({"type": "number"}),
        Integer => json!({"type": "integer", "minimum": 0}),
        Nanos => json!({"type": "integer", "minimum": 0, "maximum": 999_999_999}),
        Bool => json!({"type": "boolean"}),
        Str => json!({"type": "string"}),
        Enum(values) => json!({"type": "string", "enum": values}),
        Const(c) => json!({"type": "string", "const": c}),
        // Foxglove's own form: a `oneOf` of titled constants
        IntEnum(values) => json!({
            "oneOf": values.iter().map(|(n, v)| json!({"title": n, "const": v})).collect::<Vec<_>>()
        }),
        NumberArray => json!({"type": "array", "items": {"type": "number"}}),
        StringArray => json!({"type": "array", "items": {"type": "string"}}),
        Coefficients => {
            json!({"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4})
        }
        Range => {
            json!({"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2})
        }
        Object(fields) => object_schema(fields),
        ObjectArray(fields) => json!({"type": "array", "items": object_schema(fields)}),
        Channels(names) => {
            let arr = json!({"type": "array", "items": {"type": "number"}});
            let props: Map<String, Value> =
                names.iter().map(|n| (n.to_string(), arr.clone())).collect();
            json!({"type": "object", "properties": props, "additionalProperties": arr})
        }
        Unused(_) => json!({
            "type": "array", "maxItems": 0,
            "items": {"type": "object", "properties": {}, "additionalProperties": false}
        }),
    };
    if let Value::Object(m) = &mut v {
        m.insert("description".into(), Value::String(field.doc.into()));
    }
    v
}

fn object_schema(fields: &[Field]) -> Value {
    let mut props = Map::new();
    for fl in fields {
        props.insert(fl.name.into(), field_schema(fl));
    }
    let required: Vec<Value> = fields
        .iter()
        .filter(|fl| !fl.optional)
        .map(|fl| Value::from(fl.name))
        .collect();
    let mut m = Map::new();
    m.insert("type".into(), Value::from("object"));
    m.insert("properties".into(), Value::Object(props));
    m.insert("required".into(), Value::Array(required));
    m.insert("additionalProperties".into(), Value::Bool(false));
    Value::Object(m)
}

/// The JSON Schema (2020-12, an object schema) of a topic, or `None` for an unknown topic.
pub fn schema_for(topic_name: &str) -> Option<Value> {
    let t = topic(topic_name)?;
    let Value::Object(body) = object_schema(t.fields) else {
        return None;
    };
    let mut m = Map::new();
    m.insert("$schema".into(), Value::from(JSON_SCHEMA_DIALECT));
    m.insert("$id".into(), Value::from(schema_id(t)));
    m.insert("title".into(), Value::from(t.schema));
    m.insert("description".into(), Value::from(t.doc));
    m.extend(body);
    Some(Value::Object(m))
}

fn type_ok(ty: FieldType, v: &Value) -> Result<(), String> {
    // null: a non-finite number (see the module docs)
    let is_num = |v: &Value| v.is_number() || v.is_null();
    let array = |v: &Value, n: Option<usize>| {
        v.as_array()
            .is_some_and(|a| n.is_none_or(|n| a.len() == n) && a.iter().all(is_num))
    };
    let ok = match ty {
        Number => is_num(v),
        Integer => v.is_u64(),
        Nanos => v.as_u64().is_some_and(|n| n < 1_000_000_000),
        Bool => v.is_boolean(),
        Str => v.is_string(),
        Enum(values) => v.as_str().is_some_and(|s| values.contains(&s)),
        Const(c) => v.as_str() == Some(c),
        IntEnum(values) => v
            .as_u64()
            .is_some_and(|n| values.iter().any(|(_, x)| *x == n)),
        NumberArray => array(v, None),
        StringArray => v.as_array().is_some_and(|a| a.iter().all(Value::is_string)),
        Coefficients => array(v, Some(4)),
        Range => array(v, Some(2)),
        Object(fields) => {
            check_fields(fields, v)?;
            true
        }
        ObjectArray(fields) => match v.as_array() {
            Some(a) => {
                for (i, item) in a.iter().enumerate() {
                    check_fields(fields, item).map_err(|e| format!("[{i}].{e}"))?;
                }
                true
            }
            None => false,
        },
        Channels(_) => v
            .as_object()
            .is_some_and(|m| m.values().all(|x| array(x, None))),
        Unused(_) => v.as_array().is_some_and(Vec::is_empty),
    };
    if ok {
        Ok(())
    } else {
        Err(format!("expected {}, got {}", expected(ty), short(v)))
    }
}

fn expected(ty: FieldType) -> String {
    match ty {
        Number => "a number".into(),
        Integer => "a non-negative integer".into(),
        Nanos => "an integer in [0, 999999999]".into(),
        Bool => "true or false".into(),
        Str => "a string".into(),
        Enum(values) => format!("one of {}", values.join(", ")),
        Const(c) => format!("\"{c}\""),
        IntEnum(values) => format!(
            "one of {}",
            values
                .iter()
                .map(|(n, v)| format!("{v} ({n})"))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        NumberArray => "an array of numbers".into(),
        StringArray => "an array of strings".into(),
        Coefficients => "an array of 4 numbers".into(),
        Range => "an array of 2 numbers".into(),
        Object(_) => "an object".into(),
        ObjectArray(_) => "an array of objects".into(),
        Channels(_) => "an object of number arrays".into(),
        Unused(_) => "an empty array".into(),
    }
}

fn short(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s
    }
}

fn check_fields(fields: &[Field], v: &Value) -> Result<(), String> {
    let Some(obj) = v.as_object() else {
        return Err(format!("expected a JSON object, got {}", short(v)));
    };
    for fl in fields {
        match obj.get(fl.name) {
            None if fl.optional => {}
            None => return Err(format!("missing field `{}`", fl.name)),
            Some(x) => type_ok(fl.ty, x).map_err(|e| format!("field `{}`: {e}", fl.name))?,
        }
    }
    if let Some(k) = obj.keys().find(|k| !fields.iter().any(|fl| fl.name == *k)) {
        return Err(format!(
            "undeclared field `{k}` (declared: {})",
            fields
                .iter()
                .map(|fl| fl.name)
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    Ok(())
}

/// Checks a message against its topic's schema: an object with every required field, each of
/// the declared JSON type (enum values, array lengths, nested objects), and no undeclared field.
/// `null` is accepted for numbers (non-finite values, see the module docs).
pub fn check(topic_name: &str, message: &Value) -> Result<(), String> {
    let t = topic(topic_name).ok_or_else(|| format!("unknown topic `{topic_name}`"))?;
    check_fields(t.fields, message)
}

fn type_doc(ty: FieldType) -> String {
    match ty {
        Number => "number".into(),
        Integer | Nanos => "integer".into(),
        Bool => "boolean".into(),
        Str => "string".into(),
        Enum(values) => values
            .iter()
            .map(|v| format!("`{v}`"))
            .collect::<Vec<_>>()
            .join(" \\| "),
        Const(c) => format!("`\"{c}\"`"),
        IntEnum(_) => "integer enum".into(),
        NumberArray => "number[]".into(),
        StringArray => "string[]".into(),
        Coefficients => "number[4]".into(),
        Range => "number[2]".into(),
        Object(fields) => format!(
            "{{{}}}",
            fields.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
        ),
        ObjectArray(fields) => format!(
            "{{{}}}[]",
            fields.iter().map(|f| f.name).collect::<Vec<_>>().join(", ")
        ),
        Channels(_) => "{channel: number[]}".into(),
        Unused(item) => format!("{item}[] (empty)"),
    }
}

/// The topic table as Markdown, for the README: one row per topic (its schema and doc), then
/// one row per field; optional fields are marked `?`.
pub fn markdown_table() -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "Messages are JSON (`json` encoding) with JSON Schema 2020-12 object schemas \
         (`jsonschema` encoding; strict: `additionalProperties: false`, `required`), \
         `publish_time = log_time` = session time, ns. Schema version {SCHEMA_VERSION}. \
         `?` marks a field that is absent when there is no value.\n\n"
    ));
    s.push_str("| Topic | Field | Type | Meaning |\n|---|---|---|---|\n");
    for t in TOPICS {
        s.push_str(&format!(
            "| `{}` | | `{}` | {} |\n",
            t.name,
            t.schema,
            t.doc.replace('|', "\\|")
        ));
        for fl in t.fields {
            s.push_str(&format!(
                "| | `{}`{} | {} | {} |\n",
                fl.name,
                if fl.optional { "?" } else { "" },
                type_doc(fl.ty),
                fl.doc.replace('|', "\\|")
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_strict_object_schema_listing_all_fields() {
        for t in TOPICS {
            let s = schema_for(t.name).unwrap();
            assert_eq!(s["type"], "object", "{}", t.name);
            assert_eq!(s["$schema"], JSON_SCHEMA_DIALECT);
            assert_eq!(s["title"], t.schema);
            assert!(s["$id"].as_str().unwrap().ends_with(t.schema));
            assert_eq!(s["additionalProperties"], false, "{}", t.name);
            let req = s["required"].as_array().unwrap();
            assert_eq!(req.len(), t.fields.iter().filter(|f| !f.optional).count());
            for fl in t.fields {
                assert!(
                    s["properties"][fl.name]["description"].is_string(),
                    "{}.{}",
                    t.name,
                    fl.name
                );
            }
        }
        assert!(schema_for("/nope").is_none());
        assert_eq!(schema_name("/hitter/hit"), "swinglab.hitter.hit");
        assert_eq!(schema_name("/event"), "foxglove.Log");
        assert_eq!(schema_name("/x/y"), "swinglab.x.y");
    }

    /// Foxglove's JSON Schema parser takes one plain `type` per property (or a `oneOf` of
    /// number constants), objects with `properties`, arrays with typed `items`: walk every
    /// schema as it does.
    #[test]
    fn every_schema_is_one_foxglove_can_parse() {
        fn walk(s: &Value, path: &str) {
            assert_eq!(s["type"], "object", "{path}");
            let props = s["properties"].as_object().expect(path);
            for (k, p) in props {
                let path = format!("{path}.{k}");
                if let Some(alts) = p["oneOf"].as_array() {
                    assert!(alts.iter().all(|a| a["const"].is_u64()), "{path}");
                    continue;
                }
                match p["type"].as_str() {
                    Some("boolean" | "string" | "number" | "integer") => {}
                    Some("object") => walk(p, &path),
                    Some("array") => match p["items"]["type"].as_str() {
                        Some("boolean" | "string" | "number" | "integer") => {}
                        Some("object") => walk(&p["items"], &path),
                        other => panic!("{path}: array items {other:?}"),
                    },
                    other => panic!("{path}: type {other:?}"),
                }
            }
        }
        for t in TOPICS {
            walk(&schema_for(t.name).unwrap(), t.name);
        }
    }

    #[test]
    fn check_names_the_bad_field() {
        let ok = json!({"line": "swing 3", "source": "script"});
        assert!(check("/command", &ok).is_ok());
        let e = check("/command", &json!({"line": "x"})).unwrap_err();
        assert!(e.contains("missing field `source`"), "{e}");
        let e = check("/command", &json!({"line": "x", "source": "robot"})).unwrap_err();
        assert!(e.contains("one of script, tui, replay"), "{e}");
        let e = check(
            "/command",
            &json!({"line": "x", "source": "tui", "extra": 1}),
        )
        .unwrap_err();
        assert!(e.contains("undeclared field `extra`"), "{e}");
        let fit = json!({"after_swing": 3, "coefficients": [1, 2, 3], "x_min_m": 0.1,
                         "p_min_m": 0.5, "next_x_m": 0.1, "refit": false});
        let e = check("/hitter/fit", &fit).unwrap_err();
        assert!(
            e.contains("`coefficients`") && e.contains("4 numbers"),
            "{e}"
        );
        let e = check(
            "/pitcher/margins",
            &json!({"margins": [{"name": "tau", "limit": 1, "peak": 2, "margin": -1}]}),
        )
        .unwrap_err();
        assert!(e.contains("[0].missing field `worst_time_s`"), "{e}");
        let log = |level: u64| {
            json!({"timestamp": {"sec": 1, "nsec": 5}, "level": level, "message": "m",
                   "name": "notice"})
        };
        assert!(check("/event", &log(4)).is_ok());
        assert!(check("/event", &log(6)).unwrap_err().contains("4 (ERROR)"));
        // NaN written as null is accepted for a number (see the module docs), not for an integer
        let mut m = log(2);
        m["timestamp"]["nsec"] = json!(1_000_000_000u64);
        assert!(check("/event", &m).is_err());
    }

    #[test]
    fn markdown_table_lists_every_field() {
        let md = markdown_table();
        for t in TOPICS {
            assert!(md.contains(&format!("| `{}` | | `{}` |", t.name, t.schema)));
            for fl in t.fields {
                assert!(md.contains(&format!("`{}`", fl.name)));
            }
        }
    }
}
