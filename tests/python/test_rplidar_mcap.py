"""`agrinav rplidar scan --record FILE.mcap` read back by the Python `mcap` + `mcap-ros1-support`
packages (the readers Foxglove's own tooling is built on): ros1 profile, ros1msg schema that the
ros1 decoder parses, zstd chunks, messages equal to the scans the CLI printed, and a killed
recorder leaves a readable prefix that loses at most the last chunk.
"""

import json
import subprocess

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros1.decoder import DecoderFactory

from conftest import BIN, ROOT, run_agrinav

EMULATOR = ROOT / "target" / "debug" / "rplidar-emulator"


class Emulator:
    def __enter__(self):
        self.proc = subprocess.Popen([str(EMULATOR)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        self.path = self.proc.stdout.readline().strip()
        assert self.path.startswith("/dev/"), self.path
        return self.path

    def __exit__(self, *exc):
        self.proc.stdin.close()
        self.proc.wait(timeout=30)


def ranges_of(line):
    return np.asarray([np.inf if r is None else r for r in line["ranges_m"]], dtype=np.float32)


def test_recorded_scans_decode_with_mcap_ros1(tmp_path):
    out = tmp_path / "scan.mcap"
    with Emulator() as port:
        proc = run_agrinav("rplidar", "scan", "--port", port, "--count", 4, "--json", "--record", out)
    printed = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(printed) == 4
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros1"
        summary = reader.get_summary()
        assert summary.statistics.message_count == 4
        assert {c.compression for c in summary.chunk_indexes} == {"zstd"}
        msgs = list(reader.iter_decoded_messages(topics=["/scan"]))
    assert len(msgs) == 4
    for i, ((schema, channel, message, scan), line) in enumerate(zip(msgs, printed)):
        assert schema.name == "sensor_msgs/LaserScan"
        assert schema.encoding == "ros1msg"
        assert channel.message_encoding == "ros1"
        assert channel.metadata["md5sum"] == "90c7ef2dc6895d81024acba2ac42f369"
        assert scan.header.seq == i
        assert scan.header.frame_id == "laser"
        assert scan.header.stamp.to_nsec() == line["stamp_us"] * 1000
        assert message.log_time == line["stamp_us"] * 1000
        assert np.float32(scan.angle_min) == np.float32(line["angle_min_rad"])
        assert np.float32(scan.angle_increment) == np.float32(line["angle_increment_rad"])
        # rplidar_ros's angle_max for the compensated span is π − 0 as a float32.
        assert np.float32(scan.angle_max) == np.float32(np.pi)
        assert np.float32(scan.range_min) == np.float32(0.15)
        assert scan.range_max == 30.0
        assert scan.scan_time > 0
        assert np.isclose(scan.time_increment, scan.scan_time / 3559, rtol=1e-6)
        np.testing.assert_array_equal(np.asarray(scan.ranges, dtype=np.float32), ranges_of(line))
        np.testing.assert_array_equal(np.asarray(scan.intensities, dtype=np.float32), np.asarray(line["intensities"], dtype=np.float32))


def test_a_killed_recording_keeps_every_closed_chunk(tmp_path):
    out = tmp_path / "killed.mcap"
    printed = []
    errors = open(tmp_path / "stderr.txt", "w+")
    with Emulator() as port:
        # 64 KiB chunks: a chunk closes after every third scan (3560 × 8 bytes each).
        proc = subprocess.Popen(
            [str(BIN), "rplidar", "scan", "--port", port, "--json", "--record", out, "--record-chunk-kib", "64"],
            stdout=subprocess.PIPE,
            stderr=errors,
            text=True,
        )
        try:
            for line in proc.stdout:
                printed.append(json.loads(line))
                if len(printed) == 15:
                    break
            proc.kill()
            proc.wait(timeout=30)
        finally:
            if proc.poll() is None:
                proc.kill()
    errors.seek(0)
    assert len(printed) == 15, errors.read()
    # Read the damaged file record by record (no summary, an unfinished chunk at the end) and
    # decode each message with the ros1 decoder.
    recovered = []
    schemas, channels = {}, {}
    factory = DecoderFactory()
    with open(out, "rb") as f:
        try:
            for record in StreamReader(f).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    channel = channels[record.channel_id]
                    decode = factory.decoder_for(channel.message_encoding, schemas[channel.schema_id])
                    recovered.append(decode(record.data))
        except McapError as e:
            # The chunk being built when the process died: cut short (EndOfFile), or its
            # length still the writer's placeholder (RecordLengthLimitExceeded).
            print(f"stream ends with {type(e).__name__}")
    # Each scan is recorded before it is printed, so the 15 printed scans are in the file unless
    # they sit in the chunk being built: 64 KiB hold at most 3 scans of 3560 × 8 bytes.
    assert len(recovered) >= 15 - 3, f"recovered {len(recovered)} of {len(printed)} printed scans"
    for scan, line in zip(recovered, printed):
        assert scan.header.stamp.to_nsec() == line["stamp_us"] * 1000
        np.testing.assert_array_equal(np.asarray(scan.ranges, dtype=np.float32), ranges_of(line))
