"""Message schemas and codec shared by every stream and every recording (pure: protobuf only)."""

from assess.wire.codec import (
    SCHEMA_VERSION,
    AxleEvent,
    FrameCounters,
    StrainBlock,
    WireError,
    decode,
    decode_strain,
    encode,
    encode_strain,
    message_class,
    strain_message,
)

__all__ = [
    "SCHEMA_VERSION",
    "AxleEvent",
    "FrameCounters",
    "StrainBlock",
    "WireError",
    "decode",
    "decode_strain",
    "encode",
    "encode_strain",
    "message_class",
    "strain_message",
]
