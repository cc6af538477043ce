"""WiiMote byte protocol against byte strings computed by hand (wiibrew "Wiimote",
Linux hid-wiimote handler_accel); calibration checksum and its fallback copy."""

from __future__ import annotations

import numpy as np
import pytest

from evo.live import protocol as p


def test_decode_hand_computed_report():
    # x = 695 = 0b10_1011_0111 -> high 0xAD, low bits 0b11 in byte 1 bits 6..5 (0x60)
    # y = 510 = 0b01_1111_1110 -> high 0x7F, bit 1 in byte 2 bit 5 (0x20)
    # z = 514 = 0b10_0000_0010 -> high 0x80, bit 1 in byte 2 bit 6 (0x40)
    report = bytes([0x31, 0x60, 0x60, 0xAD, 0x7F, 0x80])
    assert p.decode_accel(report) == (695, 510, 514)
    assert p.encode_accel(695, 510, 514) == report


@pytest.mark.parametrize("b1,b2,expected", [
    (0x00, 0x00, (512, 512, 512)),
    (0x20, 0x00, (513, 512, 512)),   # X bit 0 = byte 1 bit 5
    (0x40, 0x00, (514, 512, 512)),   # X bit 1 = byte 1 bit 6
    (0x60, 0x00, (515, 512, 512)),
    (0x00, 0x20, (512, 514, 512)),   # Y bit 1 = byte 2 bit 5
    (0x00, 0x40, (512, 512, 514)),   # Z bit 1 = byte 2 bit 6
    (0x9F, 0x9F, (512, 512, 512)),   # every button bit set: no accelerometer bit
    (0xFF, 0xFF, (515, 514, 514)),
])
def test_every_low_bit(b1, b2, expected):
    assert p.decode_accel([0x31, b1, b2, 0x80, 0x80, 0x80]) == expected


def test_y_and_z_lose_bit_zero_on_the_wire():
    assert p.decode_accel(p.encode_accel(1023, 1023, 1023)) == (1023, 1022, 1022)
    assert p.decode_accel(p.encode_accel(0, 1, 1)) == (0, 0, 0)
    with pytest.raises(ValueError):
        p.encode_accel(1024, 0, 0)


def test_output_reports():
    assert p.SET_REPORTING_31 == bytes([0x12, 0x04, 0x31])
    assert [p.led_report(i) for i in range(3)] == [b"\x11\x10", b"\x11\x20", b"\x11\x40"]
    assert p.read_memory_report(0x0016, 10) == bytes([0x17, 0x00, 0x00, 0x00, 0x16, 0x00, 0x0A])


WIIBREW_BLOCK = bytes.fromhex("828282159C9C9E38403E")  # wiibrew's sample dump of 0x0020


def test_wiibrew_sample_block_checksum_and_values():
    # 0x82*3 + 0x15 + 0x9C*2 + 0x9E + 0x38 + 0x40 + 0x55 = 0x43E -> 0x3E
    assert p.checksum(WIIBREW_BLOCK) == 0x3E
    cal = p.parse_calibration(WIIBREW_BLOCK)
    # zero: 0x82 << 2 = 520, low 0x15 = --01 01 01 -> 521 each
    assert cal.zero == (521, 521, 521)
    # 1 g: 0x9C << 2 = 624 (+3), 624 (+2), 0x9E << 2 = 632 (+0); low 0x38 = --11 10 00
    assert cal.one_g == (627, 626, 632)
    assert p.calibration_block(cal, byte8=0x40) == WIIBREW_BLOCK


def test_bad_checksum_is_refused():
    bad = WIIBREW_BLOCK[:9] + b"\x3F"
    with pytest.raises(ValueError, match="checksum"):
        p.parse_calibration(bad)


def test_read_reply_roundtrip():
    r = p.read_reply(0x0016, WIIBREW_BLOCK)
    assert len(r) == 22 and r[3] == 0x90  # size 10 -> S = 9, no error
    d = p.decode_read_reply(r)
    assert d.address == 0x16 and d.error == 0 and d.data == WIIBREW_BLOCK


def test_calibration_scale():
    cal = p.Calibration((500, 510, 520), (600, 610, 625))
    g = cal.to_g(np.array([[600, 510, 415]]))
    assert np.allclose(g, [[1.0, 0.0, -1.0]])
    assert np.allclose(cal.to_counts(g), [[600, 510, 415]])
