#!/usr/bin/python3
"""wingman's Python example: talks to wingmand with Debian's python3-grpcio and stubs generated
from proto/ (the build writes them to build/<preset>/python; or generate them yourself with
  protoc -Iproto --python_out=OUT --grpc_python_out=OUT \
         --plugin=protoc-gen-grpc_python=/usr/bin/grpc_python_plugin proto/wingman/v1/wingman.proto).

  python3 examples/python/wingman_example.py --server 127.0.0.1:50151 sessions
  python3 examples/python/wingman_example.py track DIR --init x,y,w,h [--target-size 0.5]
  python3 examples/python/wingman_example.py range --session ID [--watch N]
  python3 examples/python/wingman_example.py follow --session ID --pose x,y,z

`track` streams the PNG/JPEG files of DIR (or DIR/img) as encoded frames, lockstep (no image
library needed: the daemon decodes them), prints one line per frame and closes the session.
"""
import argparse
import glob
import math
import os
import queue
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
STUBS = os.environ.get("WINGMAN_PY_STUBS", os.path.join(ROOT, "build", "default", "python"))
sys.path.insert(0, STUBS)

try:
    import grpc
    from wingman.v1 import wingman_pb2 as pb
    from wingman.v1 import wingman_pb2_grpc as pb_grpc
except ImportError as e:  # pragma: no cover - a setup problem, explained to the user
    sys.exit(f"wingman_example: {e}. Install python3-grpcio python3-protobuf and build the stubs "
             f"(cmake --build --preset default), or set WINGMAN_PY_STUBS (looked in {STUBS}).")

STATUS = {v.number: v.name.replace("TRACK_STATUS_", "").lower()
          for v in pb.TrackStatus.DESCRIPTOR.values}


def image_size(data):
    """(width, height) of PNG or JPEG bytes, from the header; None if neither."""
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return struct.unpack(">II", data[16:24])
    if data[:2] != b"\xff\xd8":
        return None
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            return None
        marker, length = data[i + 1], struct.unpack(">H", data[i + 2:i + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2, 0xC3):  # start of frame: precision, height, width
            h, w = struct.unpack(">HH", data[i + 5:i + 9])
            return w, h
        i += 2 + length
    return None


def frame_files(path):
    img = os.path.join(path, "img")
    folder = img if os.path.isdir(img) else path
    files = []
    for ext in ("*.png", "*.PNG", "*.jpg", "*.jpeg", "*.JPG"):
        files += glob.glob(os.path.join(folder, ext))
    return sorted(files)


def track(stub, args):
    files = frame_files(args.source)
    if not files:
        sys.exit(f"wingman_example: no PNG/JPEG files in {args.source}")
    first = open(files[0], "rb").read()
    size = image_size(first)
    if size is None and not args.size:
        sys.exit("wingman_example: cannot read the first frame's size: give --size WxH")
    width, height = size if size else map(int, args.size.split("x"))
    # Without --target-size the daemon takes the target size from the calibration file (and,
    # when the file gives its width and height, measures range by the box's area scale).
    target_size = args.target_size or (0.0 if args.calibration else 0.5)
    req = pb.OpenSessionRequest(image_width=width, image_height=height,
                                target_size_m=target_size)
    if args.calibration:
        req.calibration_file = os.path.abspath(args.calibration)
    else:
        req.intrinsics.fx = req.intrinsics.fy = float(width)
        req.intrinsics.cx, req.intrinsics.cy = (width - 1) / 2.0, (height - 1) / 2.0
    info = stub.OpenSession(req, timeout=5)
    x, y, w, h = (float(v) for v in args.init.split(","))

    # Lockstep: the next frame is sent when the previous one's result has arrived (the daemon's
    # queue keeps only the newest frames, so a file read faster than it is tracked would drop).
    ready = queue.Queue()
    ready.put(True)

    def requests():
        for i, name in enumerate(files[: args.frames or None]):
            ready.get()
            data = open(name, "rb").read()
            fmt = pb.PIXEL_FORMAT_PNG if data[:4] == b"\x89PNG" else pb.PIXEL_FORMAT_JPEG
            r = pb.TrackRequest(frame=pb.Frame(format=fmt, data=data, timestamp_ns=i * 40_000_000),
                                sequence=i)
            if i == 0:
                r.session_id = info.session_id
                r.init_box.x, r.init_box.y, r.init_box.w, r.init_box.h = x, y, w, h
            yield r

    try:
        for resp in stub.Track(requests()):
            ready.put(True)
            rb = resp.range_bearing
            geo = (f"range {rb.range_m:6.2f} m  az {math.degrees(rb.azimuth_rad):+6.2f}  "
                   f"el {math.degrees(rb.elevation_rad):+6.2f} deg" if rb.valid else "no estimate")
            print(f"frame {resp.frame_index:4d} {STATUS.get(resp.status, '?'):<11} "
                  f"box {resp.box.x:.1f},{resp.box.y:.1f},{resp.box.w:.1f},{resp.box.h:.1f}  {geo}  "
                  f"{resp.latency_ms:.2f} ms")
    finally:
        if not args.keep:
            stub.CloseSession(pb.CloseSessionRequest(session_id=info.session_id), timeout=5)


def show_rb(rb):
    if not rb.valid:
        return f"frame {rb.frame_index} {STATUS.get(rb.status, '?')}: no estimate"
    return (f"frame {rb.frame_index} {STATUS.get(rb.status, '?')}: range {rb.range_m:.2f} m "
            f"(+-{rb.range_sigma_m:.2f})  az {math.degrees(rb.azimuth_rad):+.2f} deg  "
            f"el {math.degrees(rb.elevation_rad):+.2f} deg  age {rb.age_s:.3f} s")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--server", default="127.0.0.1:50151")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("sessions")
    t = sub.add_parser("track")
    t.add_argument("source")
    t.add_argument("--init", required=True)
    t.add_argument("--target-size", type=float,
                   help="metres; default: the calibration's, else 0.5")
    t.add_argument("--calibration")
    t.add_argument("--size")
    t.add_argument("--frames", type=int, default=0)
    t.add_argument("--keep", action="store_true")
    r = sub.add_parser("range")
    r.add_argument("--session", required=True)
    r.add_argument("--watch", type=int, default=0, help="print this many pushed estimates")
    f = sub.add_parser("follow")
    f.add_argument("--session", required=True)
    f.add_argument("--pose", required=True)
    args = p.parse_args()

    channel = grpc.insecure_channel(args.server, options=[
        ("grpc.max_send_message_length", 64 << 20), ("grpc.max_receive_message_length", 64 << 20)])
    stub = pb_grpc.WingmanStub(channel)
    try:
        if args.command == "sessions":
            for s in stub.ListSessions(pb.ListSessionsRequest(), timeout=5).sessions:
                print(f"{s.session_id}: {s.image_width}x{s.image_height} backend {s.backend} "
                      f"frames {s.frames_processed} streaming {s.streaming}")
        elif args.command == "track":
            track(stub, args)
        elif args.command == "range":
            if args.watch:
                for i, rb in enumerate(stub.WatchRangeBearing(
                        pb.WatchRangeBearingRequest(session_id=args.session))):
                    print(show_rb(rb))
                    if i + 1 >= args.watch:
                        break
            else:
                print(show_rb(stub.GetRangeBearing(
                    pb.GetRangeBearingRequest(session_id=args.session), timeout=5)))
        elif args.command == "follow":
            x, y, z = (float(v) for v in args.pose.split(","))
            latest = stub.GetRangeBearing(pb.GetRangeBearingRequest(session_id=args.session), timeout=5)
            req = pb.GetFollowWaypointRequest(session_id=args.session)
            req.follower_pose.position.x, req.follower_pose.position.y = x, y
            req.follower_pose.position.z = z
            req.follower_pose.timestamp_ns = latest.timestamp_ns
            wp = stub.GetFollowWaypoint(req, timeout=5)
            print(f"valid {wp.valid}  waypoint ({wp.waypoint.x:.2f}, {wp.waypoint.y:.2f}, "
                  f"{wp.waypoint.z:.2f})  source {pb.LeaderSource.Name(wp.source)}  "
                  f"selection {pb.WaypointSelection.Name(wp.selection)}")
    except grpc.RpcError as e:
        sys.exit(f"wingman_example: {e.code().name}: {e.details()}")


if __name__ == "__main__":
    main()
