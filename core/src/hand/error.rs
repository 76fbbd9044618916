//! What the hand refuses: a robot description, a joint value, an actuator value, a contact
//! search. Each variant carries the joint, link, actuator or element it is about, so the caller
//! can show it or act on it without parsing a message.

/// A robot description, joint or actuator value the hand model cannot take.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HandError {
    /// The description itself is malformed or inconsistent.
    #[error(transparent)]
    Urdf(#[from] UrdfProblem),
    /// No joint has this name.
    #[error("the model has no joint '{joint}'")]
    UnknownJoint {
        /// The name asked for.
        joint: String,
    },
    /// A joint recording's sample holds the wrong number of values.
    #[error("{given} joint values given, the recording names {expected} joints")]
    JointCount {
        /// Values given.
        given: usize,
        /// Joints named.
        expected: usize,
    },
    /// The auto-grasp found no upright object in the cloud at the grasp height.
    #[error("no upright object at the grasp height: give its height and place with --target X,Y,Z")]
    NoUprightObject,
    /// Every pose the auto-grasp tried starts with the open hand touching the object.
    #[error("every wrist pose tried starts with the open hand inside the object")]
    NoClearPose,
    /// No link has this name.
    #[error("the model has no link '{link}'")]
    UnknownLink {
        /// The name asked for.
        link: String,
    },
    /// The joint is fixed: it has no value to set.
    #[error("joint '{joint}' is fixed")]
    FixedJoint {
        /// The joint.
        joint: String,
    },
    /// The joint follows another (URDF `mimic`): set its leader.
    #[error("joint '{joint}' mimics '{leader}'; set that one instead")]
    MimicJoint {
        /// The joint asked for.
        joint: String,
        /// The joint it follows.
        leader: String,
    },
    /// A joint value is NaN or infinite.
    #[error("joint '{joint}': value {value} is not finite")]
    JointNotFinite {
        /// The joint.
        joint: String,
        /// The value given.
        value: f64,
    },
    /// A joint value lies outside the joint's limits.
    #[error("joint '{joint}': {value} is outside its limits [{lower}, {upper}]")]
    JointOutOfLimits {
        /// The joint.
        joint: String,
        /// The value given (radians or metres).
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// Actuator units other than `rad`, `deg` or `ticks`.
    #[error("unknown units '{units}': use rad, deg or ticks")]
    UnknownUnits {
        /// The text given.
        units: String,
    },
    /// An actuator value is NaN or infinite.
    #[error("{actuator} (bus {bus_id}): value {value} is not finite")]
    ActuatorNotFinite {
        /// Actuator name, e.g. `index_flexion`.
        actuator: &'static str,
        /// Its Dynamixel bus ID.
        bus_id: u8,
        /// The value given.
        value: f64,
    },
    /// A value in ticks outside the actuator's tick range.
    #[error("{actuator} (bus {bus_id}): {ticks} ticks is outside {min}..{max}")]
    TicksOutOfRange {
        /// Actuator name.
        actuator: &'static str,
        /// Its Dynamixel bus ID.
        bus_id: u8,
        /// The value given.
        ticks: f64,
        /// Lowest tick value.
        min: f64,
        /// Highest tick value.
        max: f64,
    },
    /// An actuator value whose joint angle lies outside the joint's limits.
    #[error(
        "{actuator} (bus {bus_id}): {angle_rad:.6} rad is outside the joint's limits [{lower_rad:.6}, {upper_rad:.6}]"
    )]
    ActuatorOutOfLimits {
        /// Actuator name.
        actuator: &'static str,
        /// Its Dynamixel bus ID.
        bus_id: u8,
        /// The joint angle the value maps to.
        angle_rad: f64,
        /// Lower joint limit.
        lower_rad: f64,
        /// Upper joint limit.
        upper_rad: f64,
    },
    /// Not one value per actuator.
    #[error("{given} actuator values given, the RH8D has {expected}")]
    ActuatorCount {
        /// How many were given.
        given: usize,
        /// How many actuators the hand has.
        expected: usize,
    },
    /// The model's joints fit none of the RH8D namings the actuators bind to.
    #[error("not an RH8D model: its joints fit no known naming ({})", attempts_text(.attempts))]
    NotRh8d {
        /// Each naming tried, and why it did not fit.
        attempts: Vec<(&'static str, BindProblem)>,
    },
    /// A sample of a recording the model cannot take.
    #[error("sample {sample} (t = {time_s} s): {problem}")]
    AtSample {
        /// 1-based sample number.
        sample: usize,
        /// Its time, seconds.
        time_s: f64,
        /// What is wrong with it.
        problem: Box<HandError>,
    },
    /// A contact search on a cloud with no point.
    #[error("the cloud is empty")]
    EmptyCloud,
    /// A tactile image could not be encoded.
    #[error("cannot encode the tactile image: {0}")]
    Encode(String),
}

/// Why an actuator could not be bound to a joint of the model.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BindProblem {
    /// No joint name ends in the suffix.
    #[error("no joint named '…{suffix}'")]
    NoJoint {
        /// The name suffix looked for.
        suffix: &'static str,
    },
    /// Several joint names end in the suffix.
    #[error("several joints end in '{suffix}'")]
    SeveralJoints {
        /// The name suffix looked for.
        suffix: &'static str,
    },
    /// The joint found is fixed or a mimic, where an actuator needs an independent joint.
    #[error("joint '{joint}' should be independent (it is fixed or a mimic)")]
    NotIndependent {
        /// The joint found.
        joint: String,
    },
    /// The kinematic tree is not the RH8D's (a wrist chain of three joints, then a thumb of four
    /// and four fingers of three).
    #[error("{0}")]
    Structure(String),
}

/// What is wrong with a URDF description.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UrdfProblem {
    /// The XML is not a URDF robot.
    #[error("not a valid URDF: {0}")]
    Invalid(String),
    /// A xacro macro file, which must be expanded into URDF first.
    #[error(
        "this is a xacro file, not a URDF: expand it first (`xacro FILE.urdf.xacro > FILE.urdf`, or `ros2 run xacro xacro …`) and open the result"
    )]
    Xacro,
    /// The robot has no link.
    #[error("the robot has no links")]
    NoLinks,
    /// Two links share a name.
    #[error("two links are named '{link}'")]
    DuplicateLink {
        /// The name.
        link: String,
    },
    /// Two joints share a name.
    #[error("two joints are named '{joint}'")]
    DuplicateJoint {
        /// The name.
        joint: String,
    },
    /// An element holds NaN or an infinity.
    #[error("{element} has a non-finite number")]
    NonFinite {
        /// The element, e.g. `joint 'x'` or `visual of link 'y'`.
        element: String,
    },
    /// A geometry size is negative or not finite.
    #[error("{element}: {quantity} is {value}")]
    BadSize {
        /// The element, e.g. `collision of link 'y'`.
        element: String,
        /// Which size, e.g. `radius`.
        quantity: &'static str,
        /// The value found.
        value: f64,
    },
    /// A joint names a link that does not exist.
    #[error("joint '{joint}': {role} link '{link}' does not exist")]
    MissingLink {
        /// The joint.
        joint: String,
        /// `parent` or `child`.
        role: &'static str,
        /// The link named.
        link: String,
    },
    /// A joint's parent and child are the same link.
    #[error("joint '{joint}': link '{link}' is its own parent")]
    OwnParent {
        /// The joint.
        joint: String,
        /// The link.
        link: String,
    },
    /// A link is the child of two joints.
    #[error("joint '{joint}': link '{link}' already has a parent joint")]
    TwoParents {
        /// The second joint.
        joint: String,
        /// The link.
        link: String,
    },
    /// A joint type other than revolute, continuous, prismatic or fixed.
    #[error("joint '{joint}': joint type {kind} is not supported")]
    UnsupportedJointType {
        /// The joint.
        joint: String,
        /// The type found.
        kind: String,
    },
    /// A moving joint whose axis is the zero vector.
    #[error("joint '{joint}': axis is zero")]
    ZeroAxis {
        /// The joint.
        joint: String,
    },
    /// Joint limits with `lower > upper` or NaN.
    #[error("joint '{joint}': limits [{lower}, {upper}] are not an interval")]
    BadLimits {
        /// The joint.
        joint: String,
        /// Lower limit found.
        lower: f64,
        /// Upper limit found.
        upper: f64,
    },
    /// Every link has a parent.
    #[error("every link has a parent: the joints form a cycle")]
    NoRoot,
    /// Several links have no parent.
    #[error("the model has {} roots ({}): links must form one tree", .links.len(), .links.join(", "))]
    SeveralRoots {
        /// The parentless links.
        links: Vec<String>,
    },
    /// Joints that the root does not reach.
    #[error("some joints are not connected to the root: the joints form a cycle")]
    Disconnected,
    /// A mimic joint follows a joint that does not exist.
    #[error("joint '{joint}' mimics '{leader}', which does not exist")]
    MimicOfUnknown {
        /// The mimic joint.
        joint: String,
        /// The joint named as its leader.
        leader: String,
    },
    /// A joint mimics itself.
    #[error("joint '{joint}' mimics itself")]
    MimicOfItself {
        /// The joint.
        joint: String,
    },
    /// A chain of mimics loops.
    #[error("joint '{joint}': its mimic chain never reaches an independent joint")]
    MimicLoop {
        /// The joint whose chain loops.
        joint: String,
    },
    /// A mimic chain ends at a fixed joint.
    #[error("joint '{joint}' mimics the fixed joint '{leader}'")]
    MimicOfFixed {
        /// The mimic joint.
        joint: String,
        /// The fixed joint at the end of its chain.
        leader: String,
    },
}

fn attempts_text(attempts: &[(&'static str, BindProblem)]) -> String {
    let parts: Vec<String> = attempts
        .iter()
        .map(|(naming, problem)| format!("{naming}: {problem}"))
        .collect();
    parts.join("; ")
}
