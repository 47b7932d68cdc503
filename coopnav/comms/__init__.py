"""Status reports and range requests in real modem frames: quantised fields, three formats, the codec.

Pure: bytes in, records out, no I/O. See :mod:`coopnav.comms.formats` for
what each format carries and :mod:`coopnav.comms.codec` for the round trip.
"""

from coopnav.comms.codec import Addresses, decode, encode_report, encode_request
from coopnav.comms.fields import Field
from coopnav.comms.formats import FLOAT64, FORMATS, MICROMODEM_32, MINI_96, FrameFormat, frame_format

__all__ = [
    "FLOAT64",
    "FORMATS",
    "MICROMODEM_32",
    "MINI_96",
    "Addresses",
    "Field",
    "FrameFormat",
    "decode",
    "encode_report",
    "encode_request",
    "frame_format",
]
