#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets (fuzz/corpus/<target>/): the packets of the unit
tests (tests/drivers/*_protocol_test.cpp), written from the protocol documents. Run it again after
changing them; the files are checked in."""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))


def write(target, name, data):
    d = os.path.join(HERE, "corpus", target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def checksummed(body):
    return body + struct.pack("<HHI", 0xFFFF, 8, sum(body) & 0xFFFFFFFF)


def navdata_header(state, seq, vision=1):
    return struct.pack("<IIII", 0x55667788, state, seq, vision)


def demo_option(ctrl=2 << 16, bat=87, theta=1500.0, phi=-250.0, psi=90000.0, alt=1234,
                vx=100.0, vy=-50.0, vz=0.0, frames=7):
    ident = [1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0]
    body = struct.pack("<IIfffifffI", ctrl, bat, theta, phi, psi, alt, vx, vy, vz, frames)
    body += struct.pack("<9f3fII", *ident, 0, 0, 0, 0, 3)
    body += struct.pack("<9f3f", *ident, 0, 0, 2.0)
    return struct.pack("<HH", 0, 4 + len(body)) + body


def time_option(sec, usec):
    return struct.pack("<HHI", 1, 8, (sec << 21) | usec)


# navdata: the test's hand-written packet, a bootstrap packet, a flying one, a broken checksum
hand = navdata_header(0x40000003, 300) + demo_option() + time_option(5, 250000) + \
    struct.pack("<HH4B", 16, 8, 0xAA, 0xBB, 0xCC, 0xDD)
write("navdata", "hand_written", checksummed(hand))
write("navdata", "bootstrap", checksummed(navdata_header(1 << 11, 1, 0)))
flying = navdata_header(0x00000001 | (1 << 10), 5000) + demo_option(ctrl=3 << 16, bat=55, alt=900) + \
    time_option(100, 1)
write("navdata", "flying", checksummed(flying))
full = navdata_header(0x00000001, 77, 0) + time_option(7, 125000) + \
    struct.pack("<HH3H3h2hI9HIih", 2, 52, 2040, 2050, 2510, -12, 34, -56, 7, -8, 12150,
                100, 200, 300, 400, 500, 600, 700, 1, 2, 123456, -789, -41) + \
    struct.pack("<HH8B4f3if3if", 9, 60, 10, 20, 30, 40, 50, 60, 70, 80, 1.25, -0.5, 2.0, -3.0,
                -100, 200, -300, 0.125, 1, -2, 3, 4.5) + \
    struct.pack("<HHII", 26, 12, 3, 0xDEADBEEF) + struct.pack("<HH6B", 40, 10, 1, 2, 3, 4, 5, 6)
write("navdata", "full_options", checksummed(full))
bad = bytearray(checksummed(hand))
bad[-1] ^= 0x80
write("navdata", "wrong_checksum", bytes(bad))


def pave(number, payload, frame_type=3, header_size=64):
    h = b"PaVE" + struct.pack("<BBHI", 3, 4, header_size, len(payload))
    h += struct.pack("<HHHHII", 640, 368, 640, 360, number, 123456 + 33 * number)
    h += struct.pack("<BBBBIIHBBBB2sI12s", 1, 0, frame_type, 0, 4096, 0, 1, 1, 0, 11, 4,
                     b"\0\0", len(payload), b"\0" * 12)
    h += b"\xEE" * (header_size - 64)
    return h + payload


# pave: first byte of each input is the fuzzer's chunk size
idr = pave(42, b"\x00\x00\x00\x01\x65", frame_type=1)
write("pave", "one_frame", b"\x05" + idr)
write("pave", "three_frames", b"\x01" + pave(0, bytes(10)) + pave(1, bytes(range(11))) + pave(2, b"\x01" * 12))
write("pave", "garbage_between", b"\x07" + b"xPaV\x00\x11" + pave(1, bytes(20)) +
      b"PaVE" + bytes(60) + pave(2, bytes(7)) + b"zzz" + pave(3, b"\x09"))
write("pave", "long_header", b"\x10" + pave(8, b"abc", header_size=68))
write("pave", "truncated", b"\x03" + idr[:-1])

zero = ("mid:-1;x:0;y:0;z:0;mpry:0,0,0;pitch:0;roll:0;yaw:0;vgx:0;vgy:0;vgz:0;templ:0;temph:0;"
        "tof:0;h:0;bat:0;baro:0.00;time:0;agx:0.00;agy:0.00;agz:0.00;\r\n")
landed = ("mid:-2;x:-200;y:-200;z:-200;mpry:0,0,0;pitch:1;roll:-2;yaw:-45;vgx:5;vgy:-3;vgz:0;"
          "templ:62;temph:64;tof:10;h:0;bat:87;baro:186.71;time:0;agx:-15.00;agy:8.00;"
          "agz:-998.00;\r\n")
write("tello_state", "zero", zero)
write("tello_state", "landed", landed)
write("tello_state", "later_firmware", zero[:-2] + "wifi:90;")
write("tello_state", "missing_bat", zero.replace("bat:0;", ""))

# tello_reply: first byte odd = a command, even = a reply
for i, text in enumerate(["command", "takeoff", "rc 10 -20 30 -40", "go 100 0 0 50 m3",
                          "curve 50 50 0 100 0 0 30", "jump 100 100 100 40 90 m1 m2", "cw 90",
                          "flip l", "battery?", "forward 19"]):
    write("tello_reply", "command_%d" % i, "\x01" + text)
for i, text in enumerate(["ok", "error", "error Motor stop\r\n", "87\r\n", "10dm/s"]):
    write("tello_reply", "reply_%d" % i, "\x00" + text)

# at_packet
write("at_packet", "several", "AT*REF=101,290718208\rAT*PCMD=102,1,-1085485875,0,1056964608,0\r"
      "AT*CONFIG=103,\"control:altitude_max\",\"3000\"\rAT*COMWDG=104\r")
write("at_packet", "session", "AT*CONFIG_IDS=1,\"d2e081a3\",\"be27e2e4\",\"d87f7e0c\"\r"
      "AT*CTRL=2,5,0\rAT*FTRIM=3\r")
write("at_packet", "truncated", "AT*REF=1,290718208")


def pcap_file(big, link, packets):
    e = ">" if big else "<"
    out = struct.pack(e + "IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 65535, link)
    for proto, sport, dport, payload, seq in packets:
        if proto == 17:
            l4 = struct.pack(">HHHH", sport, dport, 8 + len(payload), 0) + payload
        else:
            l4 = struct.pack(">HHIIBBHHH", sport, dport, seq, 0, 5 << 4, 0x18, 65535, 0, 0) + payload
        ip = struct.pack(">BBHHHBBHII", 0x45, 0, 20 + len(l4), 0, 0x4000, 64, proto, 0,
                         0xC0A80101, 0xC0A80102) + l4
        if link == 1:
            frame = bytes(range(12)) + b"\x08\x00" + ip
        else:
            frame = struct.pack(">HHH", 0, 1, 6) + bytes(8) + b"\x08\x00" + ip
        out += struct.pack(e + "IIII", 1700000000, 250000, len(frame), len(frame)) + frame
    return out


# pcap: navdata over Ethernet (little endian), video and state over Linux cooked (big endian)
write("pcap", "navdata_ethernet", pcap_file(False, 1, [(17, 5554, 40000, checksummed(hand), 0),
                                                     (17, 40000, 5554, b"\x01\0\0\0", 0)]))
write("pcap", "video_cooked", pcap_file(True, 113, [(6, 5555, 40001, idr[:40], 1000),
                                                  (6, 5555, 40001, idr[40:], 1040),
                                                  (6, 5555, 40001, idr[40:], 1040)]))
write("pcap", "tello_state", pcap_file(False, 113, [(17, 8889, 8890, landed.encode(), 0)]))


def mcrf4xx(data):
    """CRC-16/MCRF4XX, one bit at a time (reflected 0x1021, start 0xFFFF, no final XOR)."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


# CRC_EXTRA of the messages, as common.xml's generated headers state it
CRC_EXTRA = {0: 50, 1: 124, 30: 39, 32: 185, 76: 152, 77: 143, 84: 143, 85: 140, 245: 130, 253: 83}


def mav2(msgid, payload, seq, sysid=1, compid=1, incompat=0, extra=None):
    """A MAVLink 2 frame, trailing zeros of the payload truncated (one byte kept)."""
    while len(payload) > 1 and payload[-1] == 0:
        payload = payload[:-1]
    head = struct.pack("<BBBBBB", len(payload), incompat, 0, seq, sysid, compid) + \
        struct.pack("<I", msgid)[:3]
    crc = mcrf4xx(head + payload + bytes([CRC_EXTRA[msgid] if extra is None else extra]))
    return b"\xFD" + head + payload + struct.pack("<H", crc)


def mav1(msgid, payload, seq, sysid=1, compid=1):
    head = struct.pack("<BBBBB", len(payload), seq, sysid, compid, msgid)
    return b"\xFE" + head + payload + struct.pack("<H", mcrf4xx(head + payload + bytes([CRC_EXTRA[msgid]])))


# mavlink: first byte of each input is the fuzzer's chunk size; the frames of the unit tests
hb_px4 = mav2(0, struct.pack("<IBBBBB", 3 << 16, 2, 12, 0x51, 3, 3), seq=7)
arm = mav2(76, struct.pack("<7fHBBB", 1, 0, 0, 0, 0, 0, 0, 400, 1, 1, 0), seq=8, sysid=255, compid=190)
velocity = mav2(84, struct.pack("<I11fHBBB", 0, 0, 0, 0, 2.0, -0.5, 0, 0, 0, 0, 0, 0.25, 0x05C7, 1, 1, 8),
                seq=9, sysid=255, compid=190)
every = [
    hb_px4,
    mav2(1, struct.pack("<IIIHHhHHHHHHbIII", 0x0123ABCD, 0xFF00FF, 0x7FFFFFFF, 456, 15800, -1, 12, 3,
                        1, 2, 3, 4, -1, 0x10000001, 0x20000002, 0x30000003), seq=1),
    mav2(30, struct.pack("<I6f", 123456, 0.1, -0.2, 3.1, 0.01, -0.02, 0.5), seq=2),
    mav2(32, struct.pack("<I6f", 99, 1.5, -2.5, -10.0, 0.25, -0.75, 0.125), seq=3),
    arm,
    mav2(77, struct.pack("<HBBiBB", 22, 5, 50, -7, 255, 190), seq=4),
    velocity,
    mav2(85, struct.pack("<I11fHB", 2, *[0.5 * k for k in range(11)], 0x0FFF, 1), seq=5),
    mav2(245, struct.pack("<BB", 3, 2), seq=6),
    mav2(253, struct.pack("<B50sHB", 6, b"Takeoff detected", 0, 0), seq=7),
]
write("mavlink", "heartbeat_px4", b"\x05" + hb_px4)
write("mavlink", "every_message", b"\x40" + b"".join(every))
signed = bytearray(mav2(0, struct.pack("<IBBBBB", 3 << 16, 2, 12, 0x51, 3, 3), seq=7, incompat=1))
write("mavlink", "mixed_stream", b"\x03" + b"\x00\x55" + hb_px4 + mav1(0, hb_px4[10:19], seq=7) +
      bytes(signed) + bytes(range(0xF3, 0x100)) + b"\xAA" +
      mav2(0x123456, b"\xFD\xFE\xFD\xFE", seq=3, extra=77) + velocity)
bad = bytearray(hb_px4)
bad[12] ^= 0x40
write("mavlink", "bad_crc", b"\x07" + bytes(bad))
write("mavlink", "cut_arm", b"\x02" + arm[:-3])


# mavlink_log: telemetry logs (.tlog), each record a big-endian uint64 time in microseconds since
# 1970 and one frame
def tlog(frames, start_us=1700000000000000, step_us=20000):
    return b"".join(struct.pack(">Q", start_us + k * step_us) + f for k, f in enumerate(frames))


write("mavlink_log", "every_message", tlog(every))
write("mavlink_log", "v1_signed_unknown",
      tlog([mav1(0, hb_px4[10:19], seq=7), bytes(signed) + bytes(range(13)),
            mav2(0x123456, b"\x01\x02\x03", seq=3, extra=77), hb_px4]))
write("mavlink_log", "bad_garbage_between",
      tlog(every[:3]) + b"\xFD\x00\x06\x0A\x55" + tlog(every[3:], start_us=1700000000100000))
write("mavlink_log", "bad_start_junk", b"\x00\x06junk" + tlog(every[:2]))
write("mavlink_log", "cut_end", tlog(every[:4])[:-5])


# rtp_h264: datagrams, each after its length byte; the packets of tests/drivers/rtp_h264_test.cpp
def rtp(marker, seq, ts, payload, ssrc=0x11223344):
    return struct.pack(">BBHII", 0x80, (0x80 if marker else 0) | 96, seq, ts, ssrc) + payload


def datagrams(*packets):
    return b"".join(bytes([len(p)]) + p for p in packets)


sps, pps = bytes([0x67, 0x42, 0xC0, 0x1E, 0xDA]), bytes([0x68, 0xCE, 0x3C, 0x80])
write("rtp_h264", "single_nal", datagrams(rtp(False, 10, 3000, sps), rtp(False, 11, 3000, pps),
                                          rtp(True, 12, 3000, bytes([0x65, 0xB8, 0x01]))))
write("rtp_h264", "stap_a", datagrams(rtp(False, 1, 0, bytes([0x78, 0, 5]) + sps + bytes([0, 4]) + pps),
                                      rtp(True, 2, 0, bytes([0x65, 0x11]))))
write("rtp_h264", "fu_a", datagrams(rtp(False, 100, 9000, bytes([0x7C, 0x85, 0xA1, 0xA2])),
                                    rtp(False, 101, 9000, bytes([0x7C, 0x05, 0xA3])),
                                    rtp(True, 102, 9000, bytes([0x7C, 0x45, 0xA4, 0xA5]))))
write("rtp_h264", "lost_fragment", datagrams(rtp(False, 1, 0, sps), rtp(False, 2, 0, bytes([0x7C, 0x85, 0xA1])),
                                             rtp(True, 4, 0, bytes([0x7C, 0x45, 0xA4])),
                                             rtp(True, 5, 3000, bytes([0x41, 0x9A]))))
write("rtp_h264", "wrap_and_padding", datagrams(
    rtp(True, 65535, 0, bytes([0x41, 1])), rtp(True, 0, 3000, bytes([0x41, 2])),
    bytes([0xB1, 0x60, 0, 1, 0, 0, 0x17, 0x70, 0x11, 0x22, 0x33, 0x44, 0xAA, 0xBB, 0xCC, 0xDD,
           0xBE, 0xDE, 0, 1, 1, 2, 3, 4, 0x41, 0x9A, 0, 0, 3])))
