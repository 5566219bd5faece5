#!/usr/bin/env python3
"""A run's TensorBoard event files, read with Debian's protobuf library (python3-protobuf) and a
CRC-32C written here, independently of mira's writer: every record's framing and checksums hold,
the first event is the file version, and every progress.csv scalar of every iteration is in the
files at its step (the iteration's frames), as float32.

Usage: tensorboard_test.py MIRA_BINARY SOURCE_DIR"""
import csv, glob, math, os, struct, subprocess, sys, tempfile

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

# The messages as TensorBoard's event.proto and summary.proto define them (the fields used).
fdp = descriptor_pb2.FileDescriptorProto(name="tb_subset.proto", package="tb", syntax="proto3")
value = fdp.message_type.add(name="Value")
value.field.add(name="tag", number=1, type=9, label=1)            # string
value.field.add(name="simple_value", number=2, type=2, label=1)   # float
summary = fdp.message_type.add(name="Summary")
summary.field.add(name="value", number=1, type=11, label=3, type_name=".tb.Value")
event = fdp.message_type.add(name="Event")
event.field.add(name="wall_time", number=1, type=1, label=1)      # double
event.field.add(name="step", number=2, type=3, label=1)           # int64
event.field.add(name="file_version", number=3, type=9, label=1)   # string
event.field.add(name="summary", number=5, type=11, label=1, type_name=".tb.Summary")
pool = descriptor_pool.DescriptorPool()
pool.Add(fdp)
try:
    Event = message_factory.GetMessageClass(pool.FindMessageTypeByName("tb.Event"))
except AttributeError:  # protobuf before 4.x
    Event = message_factory.MessageFactory(pool).GetPrototype(pool.FindMessageTypeByName("tb.Event"))


def crc32c(data):
    crc = 0xFFFFFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x82F63B78 if crc & 1 else crc >> 1
    return crc ^ 0xFFFFFFFF


def masked(data):
    c = crc32c(data)
    return (((c >> 15) | (c << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def records(path):
    data = open(path, "rb").read()
    at = 0
    while at < len(data):
        (n,) = struct.unpack_from("<Q", data, at)
        (len_crc,) = struct.unpack_from("<I", data, at + 8)
        assert len_crc == masked(data[at:at + 8]), f"{path}: bad length CRC at byte {at}"
        body = data[at + 12:at + 12 + n]
        (body_crc,) = struct.unpack_from("<I", data, at + 12 + n)
        assert body_crc == masked(body), f"{path}: bad data CRC at byte {at}"
        yield body
        at += 16 + n


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def main():
    mira, source = sys.argv[1], sys.argv[2]
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "c.yaml")
        with open(config, "w") as f:
            f.write(f"extends: {source}/configs/doorkey5_ppo.yaml\n"
                    "train: {total_frames: 4096, batch_size: 1024, batch_mode: fragments}\n"
                    "env: {num_envs: 8}\n")
        run = os.path.join(tmp, "run")
        subprocess.run([mira, "train", config, "--run-dir", run, "--progress", "none"],
                       check=True, cwd=tmp, stderr=subprocess.DEVNULL)
        files = sorted(glob.glob(os.path.join(run, "tb", "events.out.tfevents.*")))
        assert len(files) == 1, f"expected one event file, found {files}"
        events = [Event.FromString(r) for r in records(files[0])]
        assert events[0].file_version == "brain.Event:2", events[0]
        scalars = {}
        for e in events[1:]:
            assert e.wall_time > 1.6e9, e.wall_time
            for v in e.summary.value:
                scalars[(e.step, v.tag)] = v.simple_value
        with open(os.path.join(run, "progress.csv")) as f:
            rows = list(csv.DictReader(f))
        assert len(events) == 1 + len(rows), (len(events), len(rows))
        checked = 0
        for row in rows:
            step = int(row["time/total_timesteps"])
            for tag, text in row.items():
                if text == "":
                    assert (step, tag) not in scalars, f"an empty cell became a value: {tag}"
                    continue
                got = scalars[(step, tag)]
                want = f32(float(text))
                assert got == want or (math.isinf(want) and got == want), (step, tag, got, want)
                checked += 1
        assert checked >= 4 * 10, checked
        print(f"tensorboard: {len(events) - 1} events, {checked} scalars match progress.csv")


main()
