#!/usr/bin/env python3
"""A robot's client of `wmfc serve`, with Python's standard library only.

    serve_client.py http://127.0.0.1:8080 frame0.png frame1.png ... [--fps 10]

Posts the frames of one inspection to POST /classify (multipart/form-data, in order) and prints
the decision the server answers: one JSON object, the final line `wmfc monitor` prints for the
same frames. Exit code 0 on an answer, 3 on an error answer (its message on stderr).
"""
import argparse
import json
import pathlib
import sys
import urllib.error
import urllib.request
import uuid

MEDIA_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


def multipart(frames):
    """The body and content type of a multipart/form-data request, one `frame` part per file."""
    boundary = uuid.uuid4().hex
    parts = []
    for frame in frames:
        media = MEDIA_TYPES.get(frame.suffix.lower(), "application/octet-stream")
        parts.append(
            f"--{boundary}\r\nContent-Disposition: form-data; name=\"frame\"; "
            f"filename=\"{frame.name}\"\r\nContent-Type: {media}\r\n\r\n".encode()
            + frame.read_bytes() + b"\r\n")
    body = b"".join(parts) + f"--{boundary}--\r\n".encode()
    return body, f"multipart/form-data; boundary={boundary}"


def classify(url, frames, fps, timeout):
    body, content_type = multipart(frames)
    request = urllib.request.Request(
        f"{url.rstrip('/')}/classify?fps={fps}", data=body, method="POST",
        headers={"Content-Type": content_type})
    with urllib.request.urlopen(request, timeout=timeout) as answer:
        return json.load(answer)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url", help="the server, e.g. http://127.0.0.1:8080")
    parser.add_argument("frames", nargs="+", type=pathlib.Path, help="PNG or JPEG frames, in order")
    parser.add_argument("--fps", type=float, default=10.0, help="frame rate of the frames")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait for the answer")
    args = parser.parse_args()
    try:
        decision = classify(args.url, args.frames, args.fps, args.timeout)
    except urllib.error.HTTPError as e:
        print(f"serve_client: {e.code}: {e.read().decode(errors='replace').strip()}", file=sys.stderr)
        return 3
    except (urllib.error.URLError, OSError) as e:
        print(f"serve_client: {args.url}: {e}", file=sys.stderr)
        return 3
    print(json.dumps(decision))
    return 0


if __name__ == "__main__":
    sys.exit(main())
