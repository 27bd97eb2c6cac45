"""How a connector value becomes an MCAP message and back.

Four kinds of channel, chosen from the first value an input records:

``image`` (``foxglove.RawImage``, JSON)
    ``uint8`` arrays of shape ``(H, W)`` (``mono8``) or ``(H, W, 3)`` (``bgr8``).
    JSON encoding with Foxglove's field list (``timestamp``, ``frame_id``,
    ``width``, ``height``, ``encoding``, ``step``, ``data`` as base64), so Foxglove
    shows the images.
``cimage`` (``foxglove.CompressedImage``, JSON)
    The same images PNG (lossless) or JPEG (with a quality) compressed; ``format``
    names the compression.
``array`` (``bvs.NDArray``, message encoding ``bvs.ndarray``)
    Any other numpy array: a little-endian ``uint32`` length N, N bytes of UTF-8
    JSON ``{"dtype": "<f4", "shape": [768, 1028]}``, then the C-order bytes. Read
    back as a read-only view of the message bytes (no copy), like a sent array.
``json`` (``bvs.Value``, message encoding ``json``)
    Everything else that JSON can hold (numbers, strings, booleans, None, lists,
    dicts with string keys; numpy scalars as numbers; tuples come back as lists).

Reading also understands channels other tools write: Foxglove ``RawImage`` /
``CompressedImage`` in JSON, and ROS 2 ``sensor_msgs/msg/Image`` /
``CompressedImage`` (CDR, decoded with mcap-ros2-support). Depth images
(``16UC1`` in millimetres, ``32FC1`` in metres) come back as ``float32`` depth
maps in metres, with 0 mm as NaN (no measurement).
"""

from __future__ import annotations

import base64
import json
import struct
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from ..errors import BVSError

IMAGE, CIMAGE, ARRAY, JSON = "image", "cimage", "array", "json"
KINDS = (IMAGE, CIMAGE, ARRAY, JSON)

_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}


def _jsonschema(title: str, props: dict[str, Any]) -> bytes:
    return json.dumps({"title": title, "type": "object", "properties": props}).encode()


@dataclass(frozen=True)
class ChannelType:
    """Schema and message encoding of one kind of channel."""

    schema_name: str
    schema_encoding: str
    schema_data: bytes
    message_encoding: str


CHANNEL_TYPES = {
    IMAGE: ChannelType("foxglove.RawImage", "jsonschema", _jsonschema("foxglove.RawImage", {
        "timestamp": _TIME,
        "frame_id": {"type": "string"},
        "width": {"type": "integer", "minimum": 0},
        "height": {"type": "integer", "minimum": 0},
        "encoding": {"type": "string"},
        "step": {"type": "integer", "minimum": 0},
        "data": {"type": "string", "contentEncoding": "base64"},
    }), "json"),
    CIMAGE: ChannelType("foxglove.CompressedImage", "jsonschema",
                        _jsonschema("foxglove.CompressedImage", {
                            "timestamp": _TIME,
                            "frame_id": {"type": "string"},
                            "data": {"type": "string", "contentEncoding": "base64"},
                            "format": {"type": "string"},
                        }), "json"),
    ARRAY: ChannelType("bvs.NDArray", "bvs.ndarray",
                       b"uint32 little-endian header length N; N bytes UTF-8 JSON "
                       b'{"dtype": numpy dtype str, "shape": [int, ...]}; C-order array bytes',
                       "bvs.ndarray"),
    JSON: ChannelType("bvs.Value", "jsonschema", b"{}", "json"),
}

_LEN = struct.Struct("<I")


class CodecError(BVSError):
    """A value that cannot be recorded, or a message that cannot be read back."""


def is_image(value: Any) -> bool:
    """True for ``uint8`` arrays of shape ``(H, W)`` or ``(H, W, 3)``."""
    return (isinstance(value, np.ndarray) and value.dtype == np.uint8 and value.size > 0
            and (value.ndim == 2 or (value.ndim == 3 and value.shape[2] == 3)))


def kind_of(value: Any, image_encoding: str = "raw") -> str:
    """The channel kind for ``value``; ``image_encoding`` is raw, png or jpeg."""
    if is_image(value):
        return IMAGE if image_encoding == "raw" else CIMAGE
    if isinstance(value, np.ndarray):
        return ARRAY
    return JSON


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"a {type(obj).__name__} cannot be recorded (not JSON, not an array)")


def _timestamp(stamp: int) -> dict[str, int]:
    return {"sec": stamp // 1_000_000_000, "nsec": stamp % 1_000_000_000}


def encode(value: Any, kind: str, stamp: int = 0, frame_id: str = "",
           image_encoding: str = "png", quality: int = 90) -> bytes:
    """Serialise ``value`` as a message of a channel of ``kind``.

    Raises
    ------
    CodecError
        When the value does not fit the kind (a channel keeps the kind of its
        first value) or is not recordable at all.
    """
    if kind == ARRAY:
        if not isinstance(value, np.ndarray):
            raise CodecError(f"expected a numpy array, got {type(value).__name__}")
        arr = np.require(value, requirements="C")   # keeps 0-d arrays 0-d
        if arr.dtype.hasobject:
            raise CodecError("an array of Python objects cannot be recorded")
        if arr.dtype.byteorder == ">":
            arr = arr.astype(arr.dtype.newbyteorder("<"))
        head = json.dumps({"dtype": arr.dtype.str, "shape": list(arr.shape)}).encode()
        return b"".join((_LEN.pack(len(head)), head, arr.reshape(-1).view(np.uint8)))
    if kind in (IMAGE, CIMAGE):
        if not is_image(value):
            raise CodecError("expected a uint8 (H, W) or (H, W, 3) image, got "
                             + (f"{value.dtype} {value.shape}" if isinstance(value, np.ndarray)
                                else type(value).__name__))
        h, w = value.shape[:2]
        msg: dict[str, Any] = {"timestamp": _timestamp(stamp), "frame_id": frame_id}
        if kind == IMAGE:
            c = 1 if value.ndim == 2 else 3
            data = np.ascontiguousarray(value)
            msg.update(width=w, height=h, encoding="mono8" if c == 1 else "bgr8", step=w * c,
                       data=base64.b64encode(data.reshape(-1)).decode("ascii"))
        else:
            ext, params = ((".png", [cv2.IMWRITE_PNG_COMPRESSION, 1]) if image_encoding == "png"
                           else (".jpg", [cv2.IMWRITE_JPEG_QUALITY, int(quality)]))
            ok, buf = cv2.imencode(ext, value, params)
            if not ok:
                raise CodecError(f"OpenCV could not encode a {value.shape} image as {ext}")
            msg.update(format="png" if ext == ".png" else "jpeg",
                       data=base64.b64encode(buf.data).decode("ascii"))
        return json.dumps(msg).encode()
    if kind == JSON:
        try:
            return json.dumps(value, default=_json_default).encode()
        except (TypeError, ValueError) as exc:
            raise CodecError(str(exc)) from None
    raise CodecError(f"unknown channel kind {kind!r}")


# -- reading --------------------------------------------------------------------

def _pixels(data: bytes | memoryview, width: int, height: int, step: int, encoding: str,
            bigendian: bool = False) -> np.ndarray:
    """An image array from raw pixel rows (``step`` bytes each) in a ROS/Foxglove encoding."""
    enc = encoding.lower()
    layouts = {"mono8": (np.uint8, 1), "8uc1": (np.uint8, 1), "bgr8": (np.uint8, 3),
               "rgb8": (np.uint8, 3), "8uc3": (np.uint8, 3), "bgra8": (np.uint8, 4),
               "rgba8": (np.uint8, 4), "mono16": (np.uint16, 1), "16uc1": (np.uint16, 1),
               "32fc1": (np.float32, 1)}
    if enc not in layouts:
        raise CodecError(f"image encoding {encoding!r} is not supported; supported: "
                         f"{', '.join(layouts)}")
    dtype, c = layouts[enc]
    dt = np.dtype(dtype).newbyteorder(">" if bigendian else "<")
    itemsize = dt.itemsize
    if step < width * c * itemsize or len(data) < step * height:
        raise CodecError(f"image data of {len(data)} bytes too short for {width}x{height} "
                         f"{encoding} with step {step}")
    rows = np.frombuffer(data, np.uint8, count=step * height).reshape(height, step)
    pix = rows[:, :width * c * itemsize]
    img = np.ascontiguousarray(pix).view(dt).reshape((height, width, c) if c > 1
                                                     else (height, width))
    if dt.byteorder == ">":
        img = img.astype(dt.newbyteorder("="))
    if enc in ("rgb8", "rgba8"):
        img = np.ascontiguousarray(img[..., [2, 1, 0, 3][:c]])
    if enc == "16uc1":  # depth in millimetres -> metres, 0 = no measurement
        depth = img.astype(np.float32) / np.float32(1000.0)
        depth[img == 0] = np.nan
        return depth
    return img


def _decompress(data: bytes | memoryview, fmt: str) -> np.ndarray:
    buf = np.frombuffer(data, np.uint8)
    if "compresseddepth" in fmt.lower():  # ROS compressed depth: 12-byte header + PNG
        img = cv2.imdecode(buf[12:], cv2.IMREAD_UNCHANGED)
        if img is not None and img.dtype == np.uint16:
            depth = img.astype(np.float32) / np.float32(1000.0)
            depth[img == 0] = np.nan
            return depth
    else:
        img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED)
    if img is None:
        raise CodecError(f"could not decode a compressed image (format {fmt!r})")
    return img


def decode_array(data: bytes | memoryview) -> np.ndarray:
    """Read a ``bvs.ndarray`` message (a read-only view of ``data``)."""
    (n,) = _LEN.unpack_from(data, 0)
    head = json.loads(bytes(data[4:4 + n]))
    dtype, shape = np.dtype(head["dtype"]), tuple(head["shape"])
    count = int(np.prod(shape)) if shape else 1
    arr = np.frombuffer(data, dtype, count=count, offset=4 + n).reshape(shape)
    arr.flags.writeable = False
    return arr


def decode(schema_name: str, message_encoding: str, data: bytes,
           decoded: Any = None) -> Any:
    """The value a message holds.

    Parameters
    ----------
    schema_name, message_encoding : str
        Of the message's channel.
    data : bytes
        The message bytes.
    decoded : object, optional
        For CDR channels, the ROS 2 message decoded by mcap-ros2-support.
    """
    if message_encoding == "bvs.ndarray":
        return decode_array(data)
    if message_encoding == "json":
        value = json.loads(data)
        if schema_name == "foxglove.RawImage":
            return _pixels(base64.b64decode(value["data"]), value["width"], value["height"],
                           value["step"], value["encoding"])
        if schema_name == "foxglove.CompressedImage":
            return _decompress(base64.b64decode(value["data"]), value.get("format", ""))
        return value
    if message_encoding == "cdr" and decoded is not None:
        if schema_name in ("sensor_msgs/msg/Image", "sensor_msgs/Image"):
            return _pixels(bytes(decoded.data), decoded.width, decoded.height, decoded.step,
                           decoded.encoding, bool(decoded.is_bigendian))
        if schema_name in ("sensor_msgs/msg/CompressedImage", "sensor_msgs/CompressedImage"):
            return _decompress(bytes(decoded.data), decoded.format)
        return decoded
    raise CodecError(f"cannot read messages of schema {schema_name!r} in encoding "
                     f"{message_encoding!r} (supported: BVS, Foxglove JSON, ROS 2 CDR)")
