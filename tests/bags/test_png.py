"""The label images' PNG codec (bags/png.py): lossless against a general decoder, and ours decodes
only what it can decode exactly."""

import zlib

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hybridtrack.bags.png import decode_png, encode_png, encode_slots, png_bound
from hybridtrack.maps.scenario import load_scenario
from hybridtrack.sensors.camera import CameraModel
from hybridtrack.sensors.oracle import OracleSegmenter


def _cv2(data: bytes) -> np.ndarray:
    return cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)


def _label_frames():
    """Oracle label images along the roundabout (lines at every angle, runs across row ends)."""
    sc = load_scenario("roundabout")
    oracle = OracleSegmenter(CameraModel(), sc.hdmap)
    route = sc.hdmap.route
    for i in range(0, len(route.x) - 1, max(1, len(route.x) // 12)):
        yield oracle.render(0.0, route.x[i], route.y[i], route.yaw[i], route.s[i], 0.0).labels.copy()


def test_a_batch_encoded_in_place_gives_each_images_png():
    """The recorder's thread: images of a pool into rows of their own, after a head of any length."""
    frames = list(_label_frames())[:5]
    pool = np.stack(frames + [np.full_like(frames[0], 3)])
    slots, rows = np.array([4, 0, 5, 2]), np.array([1, 3, 0, 2])
    starts = np.array([7, 0, 64, 13])
    outs = np.full((4, 64 + png_bound(*pool.shape[1:])), 0xAB, dtype=np.uint8)
    sizes = np.zeros(4, dtype=np.int64)
    encode_slots(pool, slots, rows, starts, outs, sizes)
    for k, r in zip(slots, rows, strict=True):
        data = outs[r, starts[r] : starts[r] + sizes[r]].tobytes()
        assert data == encode_png(pool[k]) and np.array_equal(_cv2(data), pool[k])
        assert np.all(outs[r, : starts[r]] == 0xAB)  # the head before it untouched


def test_label_images_round_trip_through_a_general_decoder_and_ours():
    sizes, painted = [], 0
    for labels in _label_frames():
        data = encode_png(labels)
        assert np.array_equal(_cv2(data), labels)
        assert np.array_equal(decode_png(data), labels)
        sizes.append(len(data))
        painted += len(np.unique(labels)) >= 3  # background and two lines or more
    assert painted >= 10 and max(sizes) < labels.nbytes / 20  # a label image is mostly runs: tens of times smaller


@settings(max_examples=200, deadline=None)
@given(arrays(np.uint8, st.tuples(st.integers(1, 40), st.integers(1, 300)),
              elements=st.sampled_from([0, 0, 0, 0, 1, 2, 3, 4, 255])))
def test_any_grey_image_round_trips(image):
    data = encode_png(image)
    assert np.array_equal(_cv2(data), image)
    assert np.array_equal(decode_png(data), image)


def test_dense_random_images_round_trip():
    rng = np.random.default_rng(0)
    for shape in [(1, 1), (3, 7), (64, 257), (590, 1640)]:
        image = rng.integers(0, 256, shape, dtype=np.uint8)
        data = encode_png(image)
        assert np.array_equal(_cv2(data), image) and np.array_equal(decode_png(data), image)


def test_other_encoders_pngs_are_left_to_a_general_decoder():
    image = np.zeros((20, 30), np.uint8)
    image[5:, 10:14] = 2
    dynamic = cv2.imencode(".png", image)[1].tobytes()  # dynamic Huffman codes, row filters
    assert decode_png(dynamic) is None
    stored = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER,
                                          cv2.IMWRITE_PNG_FILTER_NONE])[1].tobytes()
    assert np.array_equal(decode_png(stored), image)  # stored blocks, unfiltered: ours
    colour = cv2.imencode(".png", np.dstack([image] * 3))[1].tobytes()
    assert decode_png(colour) is None
    assert decode_png(b"not a png") is None


def test_a_damaged_png_is_refused_not_misread():
    image = np.zeros((50, 80), np.uint8)
    image[10:40, 20:30] = 3
    data = bytearray(encode_png(image))
    data[50] ^= 0x10  # a bit of the compressed data: the chunk's CRC no longer holds
    assert decode_png(bytes(data)) is None
    # with the chunk's CRC recomputed, the stream still fails its Adler-32 (or decodes to the wrong size)
    n = int.from_bytes(data[33:37], "big")
    body = bytes(data[41 : 41 + n])
    data[41 + n : 45 + n] = zlib.crc32(b"IDAT" + body).to_bytes(4, "big")
    assert decode_png(bytes(data)) is None
    assert decode_png(encode_png(image)[:-20]) is None  # truncated


@pytest.mark.parametrize("bad", [np.zeros((4, 4), np.uint16), np.zeros((4, 4, 3), np.uint8),
                                 np.zeros((0, 5), np.uint8), np.zeros(7, np.uint8)])
def test_encode_refuses_what_is_not_a_label_image(bad):
    with pytest.raises(ValueError, match="2-D uint8"):
        encode_png(bad)
