"""Every supported value type survives a trip through an MCAP file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bvs.record import Bag, BagWriter, codec

RNG = np.random.default_rng(3)

VALUES = {
    "f32": RNG.random((7, 5), dtype=np.float32),
    "f64_3d": RNG.random((2, 3, 4)),
    "i16": np.arange(-6, 6, dtype=np.int16).reshape(3, 4),
    "u16": np.arange(12, dtype=np.uint16),
    "bool": np.array([[True, False], [False, True]]),
    "u8_hw1": np.zeros((4, 4, 1), np.uint8),          # not an image: kept as an array
    "u8_4ch": np.ones((3, 3, 4), np.uint8),            # neither
    "big_endian": np.arange(5, dtype=">i4"),
    "scalar_array": np.array(2.5),
    "empty": np.zeros((0, 3), np.float32),
    "non_contiguous": np.arange(20.0).reshape(4, 5)[:, ::2],
    "grey": RNG.integers(0, 256, (6, 9), dtype=np.uint8),
    "bgr": RNG.integers(0, 256, (6, 9, 3), dtype=np.uint8),
    "int": 42,
    "float": -1.25,
    "str": "ground ahead",
    "bool_value": True,
    "none": None,
    "list": [1, 2.5, "x", None],
    "dict": {"a": {"b": [1, 2]}, "c": "d"},
}


def _roundtrip(tmp_path, values, **kw):
    path = tmp_path / "v.mcap"
    with BagWriter(path, **kw) as w:
        for i, (name, v) in enumerate(values.items()):
            assert w.write(name, v, log_time=1_000 + i, seq=i + 1)
    return {r.topic: r for r in Bag(path)}


@pytest.mark.parametrize("compression", ["none", "lz4", "zstd"])
def test_every_value_type_round_trips(tmp_path, compression):
    got = _roundtrip(tmp_path, VALUES, compression=compression)
    assert list(got) == list(VALUES)
    for i, (name, v) in enumerate(VALUES.items()):
        r = got[name]
        assert (r.log_time, r.sequence) == (1_000 + i, i + 1), name
        if isinstance(v, np.ndarray):
            assert isinstance(r.value, np.ndarray), name
            assert r.value.dtype == v.dtype.newbyteorder("=") and r.value.shape == v.shape, name
            assert np.array_equal(r.value, v), name
            assert not r.value.flags.writeable, name    # like a sent array
        else:
            assert r.value == v and type(r.value) is type(v), name


def test_numpy_scalars_and_tuples_come_back_as_json_values(tmp_path):
    got = _roundtrip(tmp_path, {"np": np.float32(1.5), "t": (1, 2), "i": np.int64(7)})
    assert got["np"].value == 1.5 and got["t"].value == [1, 2] and got["i"].value == 7


def test_images_are_foxglove_raw_images(tmp_path):
    path = tmp_path / "i.mcap"
    with BagWriter(path) as w:
        w.write("cam/out1", VALUES["bgr"], log_time=3_000_000_123)
    bag = Bag(path)
    ch = bag.channels[0]
    assert (ch.schema_name, ch.message_encoding, ch.schema_encoding) == (
        "foxglove.RawImage", "json", "jsonschema")
    props = json.loads(ch.schema.data)["properties"]
    assert set(props) == {"timestamp", "frame_id", "width", "height", "encoding", "step", "data"}
    msg = json.loads(bag.raw(0).data)
    assert (msg["width"], msg["height"], msg["encoding"], msg["step"]) == (9, 6, "bgr8", 27)
    assert msg["timestamp"] == {"sec": 3, "nsec": 123} and msg["frame_id"] == "cam/out1"


def test_png_is_lossless_and_jpeg_keeps_the_quality(tmp_path):
    imgs = {"grey": VALUES["grey"], "bgr": VALUES["bgr"]}
    png = _roundtrip(tmp_path, imgs, image_encoding="png")
    for name, v in imgs.items():
        assert np.array_equal(png[name].value, v)
    smooth = np.tile(np.linspace(0, 255, 64, dtype=np.uint8), (48, 1))
    for q in (30, 95):
        (tmp_path / "v.mcap").unlink()
        jpg = _roundtrip(tmp_path, {"s": smooth}, image_encoding="jpeg", quality=q)
        err = np.abs(jpg["s"].value.astype(int) - smooth).mean()
        assert jpg["s"].value.shape == smooth.shape and err < (6 if q == 30 else 2)
    bag = Bag(tmp_path / "v.mcap")
    assert bag.channels[0].schema_name == "foxglove.CompressedImage"
    assert json.loads(bag.raw(0).data)["format"] == "jpeg"


def test_an_unrecordable_value_is_counted_not_fatal(tmp_path):
    with BagWriter(tmp_path / "x.mcap") as w:
        assert not w.write("o", object(), log_time=1)
        assert w.write("o", 5, log_time=2)
    assert w.stats.rejected == 1 and [r.value for r in Bag(tmp_path / "x.mcap")] == [5]


def test_a_channel_whose_type_changes_gets_a_second_channel(tmp_path):
    path = tmp_path / "c.mcap"
    with BagWriter(path) as w:
        w.write("m/out", 1, log_time=1)
        w.write("m/out", np.zeros(3), log_time=2)
    bag = Bag(path)
    assert bag.topics() == ["m/out"] and len(bag.channels) == 2
    assert bag.read(0).value == 1 and bag.read(1).value.shape == (3,)


def test_codec_refuses_a_value_that_does_not_fit_the_kind():
    with pytest.raises(codec.CodecError, match="expected a numpy array"):
        codec.encode(3, codec.ARRAY)
    with pytest.raises(codec.CodecError, match="uint8"):
        codec.encode(np.zeros((2, 2)), codec.IMAGE)
