"""The ROS message types coopnav reads and writes, as ``.msg`` text, in rosbags typestores.

Three families:

* ``nav_msgs/msg/Odometry`` and ``std_msgs/msg/String``, which every typestore
  already knows;
* ``ros_acomms_msgs/msg/AcousticRange`` with its nested ``CST`` (the WHOI
  Micro-Modem's receive statistics), the range message of the ``ros_acomms``
  package. The text below is written from the package's published field list
  (names, types and order are the wire format; a bag recorded without embedded
  definitions is only readable if they match);
* marine navigation messages of other stacks, read as DR (never written):
  ``auv_msgs/msg/NavSts`` (the Ocean Systems Lab's ``auv_msgs``), its variant
  ``cola2_msgs/msg/NavSts`` (the same fields without the trailing ``status``
  byte), and ``ds_nav_msgs/msg/NavState`` (WHOI's ``ds_msgs``, with its
  ``ds_core_msgs/DsHeader``). Written from the packages' published ``.msg``
  field lists; every one of them is NED by definition;
* ``coopnav_msgs/msg/*``, coopnav's own records that no common ROS type carries
  (the status report with its waypoints, status requests, channel events,
  waypoint commands, relative estimates). Every number in them is ``float64``,
  so they round-trip exactly.

The ``time`` fields are ROS1's ``time`` and ROS2's ``builtin_interfaces/Time``
(rosbags parses the keyword into either), so one text serves both stores.
"""

from __future__ import annotations

from functools import cache

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

ODOMETRY = "nav_msgs/msg/Odometry"
STRING = "std_msgs/msg/String"
ACOUSTIC_RANGE = "ros_acomms_msgs/msg/AcousticRange"
CST = "ros_acomms_msgs/msg/CST"
STATUS_REPORT = "coopnav_msgs/msg/StatusReport"
STATUS_REQUEST = "coopnav_msgs/msg/StatusRequest"
COMMS_EVENT = "coopnav_msgs/msg/CommsEvent"
WAYPOINT_COMMAND = "coopnav_msgs/msg/WaypointCommand"
RELATIVE_ESTIMATE = "coopnav_msgs/msg/RelativeEstimate"
# DR and truth from other stacks (coopnav reads them, never writes them); see coopnav.io.bags.navtypes.
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COV_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
TWIST_COV_STAMPED = "geometry_msgs/msg/TwistWithCovarianceStamped"
AUV_NAVSTS = "auv_msgs/msg/NavSts"
COLA2_NAVSTS = "cola2_msgs/msg/NavSts"
DS_NAVSTATE = "ds_nav_msgs/msg/NavState"

CST_MSG = """\
# Receive statistics the modem reports for each packet (its CACST sentence).
int8 version_number
int8 mode             # 0 packet good, 1 bad CRC, 2 timed out
time toa              # time of arrival
int8 toa_mode         # clock and PPS source bits
uint16 mfd_peak       # matched-filter peak
int16 mfd_pow         # matched-filter power (dB)
int16 mfd_ratio       # peak over broadband noise
int16 mfd_spl         # sound pressure level (dB re 1 uPa)
int16 agn             # analog gain
int16 shift_ainp
int16 shift_ain
int16 shift_mfd
int16 shift_p2b
int8 rate_num
int16 src
int16 dest
int16 psk_error
int8 packet_type      # -1 unknown, 1 FSK, 2 FSK mini, 3 PSK, 4 PSK mini, 5 PSK FDP
int16 num_frames
int16 bad_frames_num
int16 snr_rss         # received signal strength (dB re 1 uPa)
float32 snr_in        # input SNR (dB)
float32 snr_out       # equaliser output SNR (dB)
float32 snr_sym       # symbol SNR, spread spectrum only (dB)
float32 mse           # equaliser mean squared error
int16 dqf             # data quality factor, FSK only
float32 dop           # Doppler
int16 noise           # noise standard deviation (dB)
int32 carrier         # Hz
int32 bandwidth       # Hz
int32 sequence_number
int16 data_rate
int16 num_data_frames
int16 num_bad_data_frames
"""

ACOUSTIC_RANGE_MSG = """\
# One acoustic range between two modems; header.stamp is the time it applies to.
std_msgs/Header header
int8 MEASUREMENT_TYPE_UNKNOWN=0
int8 MEASUREMENT_TYPE_OWTT=1
int8 MEASUREMENT_TYPE_TWTT=2
int8 measurement_type
int8 SPEED_OF_SOUND_SOURCE_INVALID=-1
int8 SPEED_OF_SOUND_SOURCE_UNKNOWN=0
int8 SPEED_OF_SOUND_SOURCE_STATIC=1
int8 SPEED_OF_SOUND_SOURCE_TOPIC=2
int8 SPEED_OF_SOUND_SOURCE_INVERTED_FROM_DISTANCE=3
int8 speed_of_sound_source
int16 src                 # modem id of the ranging initiator
int16 dest                # modem id ranged to
float32 owtt              # one-way travel time (s)
float32 tat               # turnaround time at the far end (s)
float32 range_m           # slant range (m)
float32 speed_of_sound_ms
CST cst
"""

STATUS_REPORT_MSG = """\
# What the leader told the follower over the modem: its own (DR) estimate of its state.
# header.stamp: when the follower received it (the bag time too); sent: the leader's send time.
std_msgs/Header header
time sent
string vehicle
float64 north             # m, NED
float64 east              # m
float64 depth             # m, positive down
float64 course            # rad from north toward east
float64 speed             # m/s
# ROS has no optional fields: each waypoint carries a flag saying whether it is present.
bool has_current_wp
float64 current_wp_north
float64 current_wp_east
bool has_next_wp
float64 next_wp_north
float64 next_wp_east
"""

STATUS_REQUEST_MSG = """\
# A request for a status report; header.stamp is when it arrived.
std_msgs/Header header
time sent
string src
string dst
"""

COMMS_EVENT_MSG = """\
# Something that happened on the acoustic channel (sent, delivered, lost, ...).
std_msgs/Header header
string kind
string packet
string src
string dst
string detail
"""

WAYPOINT_COMMAND_MSG = """\
# A waypoint a vehicle's behaviour commanded (NED metres).
std_msgs/Header header
string vehicle
float64 north
float64 east
float64 speed             # m/s
string state              # the behaviour's state when it commanded the waypoint
"""

RELATIVE_ESTIMATE_MSG = """\
# The correction to add to the leader's reported position, and its covariance.
std_msgs/Header header
float64 offset_north      # m
float64 offset_east       # m
float64[4] covariance     # row-major 2x2 (m^2)
"""

# auv_msgs and cola2_msgs spell their NED, RPY and DecimalLatLon types alike (field for field);
# each package's copy is registered under its own name, as a bag of either names it.
NED_MSG = """\
float64 north             # m, toward true north
float64 east              # m, toward true east
float64 depth             # m, down
"""

RPY_MSG = """\
float32 roll              # rad, about x (forward), right side down
float32 pitch             # rad, about y (starboard), nose up
float32 yaw               # rad, about z (down): the heading, clockwise from north
"""

DECIMAL_LAT_LON_MSG = """\
float64 latitude          # deg
float64 longitude         # deg
"""

_NAVSTS_FIELDS = """\
std_msgs/Header header
DecimalLatLon global_position
DecimalLatLon origin
NED position              # m, from origin
float32 altitude          # m above the seabed
geometry_msgs/Point body_velocity  # m/s, body axes (x forward, y starboard, z down)
RPY orientation
RPY orientation_rate      # rad/s
NED position_variance
RPY orientation_variance
"""

COLA2_NAVSTS_MSG = _NAVSTS_FIELDS
AUV_NAVSTS_MSG = _NAVSTS_FIELDS + "uint8 status\n"

DS_HEADER_MSG = """\
time io_time              # when the data was received or sent
uint8[16] source_uuid     # the sensor's id
"""

DS_NAVSTATE_MSG = """\
std_msgs/Header header
ds_core_msgs/DsHeader ds_header
float64 lat               # deg
float64 lon               # deg
float64 northing          # m, NED
float64 easting           # m
float64 down              # m, depth
float64 roll              # rad
float64 pitch             # rad
float64 heading           # rad, clockwise from north
float64 surge_u           # m/s, body x (forward)
float64 sway_v            # m/s, body y (starboard)
float64 heave_w           # m/s, body z (down)
float64 p                 # rad/s
float64 q                 # rad/s
float64 r                 # rad/s
geometry_msgs/Quaternion orientation
"""

# Dependencies first: a nested type must be registered before the type that uses it.
_DEFINITIONS = (
    (CST, CST_MSG),
    (ACOUSTIC_RANGE, ACOUSTIC_RANGE_MSG),
    (STATUS_REPORT, STATUS_REPORT_MSG),
    (STATUS_REQUEST, STATUS_REQUEST_MSG),
    (COMMS_EVENT, COMMS_EVENT_MSG),
    (WAYPOINT_COMMAND, WAYPOINT_COMMAND_MSG),
    (RELATIVE_ESTIMATE, RELATIVE_ESTIMATE_MSG),
    *(
        (f"{package}/msg/{name}", text)
        for package in ("auv_msgs", "cola2_msgs")
        for name, text in (("NED", NED_MSG), ("RPY", RPY_MSG), ("DecimalLatLon", DECIMAL_LAT_LON_MSG))
    ),
    (AUV_NAVSTS, AUV_NAVSTS_MSG),
    (COLA2_NAVSTS, COLA2_NAVSTS_MSG),
    ("ds_core_msgs/msg/DsHeader", DS_HEADER_MSG),
    (DS_NAVSTATE, DS_NAVSTATE_MSG),
)


@cache
def typestore(ros1: bool) -> Typestore:
    """The typestore for one ROS generation, with coopnav's types registered.

    Args:
        ros1: ``True`` for ROS1 (Noetic: ``Header`` has ``seq``), ``False`` for
            ROS2 (Humble).

    Returns:
        The store (shared; treat it as read-only).
    """
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    for name, text in _DEFINITIONS:
        store.register(get_types_from_msg(text, name))
    return store
