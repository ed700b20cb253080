"""A real RTSP server for the tests of `wmfc monitor --source rtsp://…`: GStreamer's RTSP server
(Debian's gir1.2-gst-rtsp-server-1.0, run by /usr/bin/python3 through python3-gi).

  rtsp_server.py mux FRAMES_DIR OUT.avi --fps F
      FRAMES_DIR/0000.jpg, 0001.jpg, … (until one is missing) into an MJPEG AVI, their bytes
      unchanged
  rtsp_server.py serve VIDEO.avi [--port P]
      serves the MJPEG AVI at rtsp://127.0.0.1:P/inspection, RTP over TCP only, paced at its
      frame rate; every client gets its own pipeline from the first frame. Port 0 picks a free
      one; the line "port P" on stdout says which, once the server listens.

The JPEGs travel as RTP/JPEG (RFC 2435) without a re-encode, so the RTSP client decodes the very
JPEG data of each frame that FFmpeg decodes from the AVI, and both give the same pixels.
"""

import argparse
import sys

import gi

gi.require_version("Gst", "1.0")
gi.require_version("GstRtsp", "1.0")
gi.require_version("GstRtspServer", "1.0")
from gi.repository import GLib, Gst, GstRtsp, GstRtspServer  # noqa: E402


def mux(frames_dir, out, fps):
    pipeline = Gst.parse_launch(
        f'multifilesrc location="{frames_dir}/%04d.jpg" index=0 '
        f'caps="image/jpeg,framerate={fps}/1" ! jpegparse ! avimux ! filesink location="{out}"')
    pipeline.set_state(Gst.State.PLAYING)
    message = pipeline.get_bus().timed_pop_filtered(
        60 * Gst.SECOND, Gst.MessageType.EOS | Gst.MessageType.ERROR)
    pipeline.set_state(Gst.State.NULL)
    if message is None or message.type == Gst.MessageType.ERROR:
        sys.exit("rtsp_server: mux failed: " + (message.parse_error()[0].message
                                                 if message else "timed out"))


def serve(video, port):
    server = GstRtspServer.RTSPServer()
    server.set_address("127.0.0.1")
    server.set_service(str(port))
    factory = GstRtspServer.RTSPMediaFactory()
    factory.set_launch(f'( filesrc location="{video}" ! avidemux ! jpegparse ! '
                       'rtpjpegpay name=pay0 pt=26 )')
    factory.set_shared(False)
    factory.set_protocols(GstRtsp.RTSPLowerTrans.TCP)
    server.get_mount_points().add_factory("/inspection", factory)
    if server.attach(None) == 0:
        sys.exit(f"rtsp_server: cannot listen on 127.0.0.1:{port}")
    print(f"port {server.get_bound_port()}", flush=True)
    GLib.MainLoop().run()


def main():
    parser = argparse.ArgumentParser()
    commands = parser.add_subparsers(dest="command", required=True)
    m = commands.add_parser("mux")
    m.add_argument("frames_dir")
    m.add_argument("out")
    m.add_argument("--fps", type=int, required=True)
    s = commands.add_parser("serve")
    s.add_argument("video")
    s.add_argument("--port", type=int, default=0)
    args = parser.parse_args()
    Gst.init(None)
    if args.command == "mux":
        mux(args.frames_dir, args.out, args.fps)
    else:
        serve(args.video, args.port)


if __name__ == "__main__":
    main()
