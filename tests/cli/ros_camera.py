#!/usr/bin/python3
"""The camera and the listener of the `wmfc ros` tests, written with Debian's rospy (a client
independent of wmfc's roscpp node): plays a folder of frames as sensor_msgs/Image and collects
what the node publishes.

    tests/cli/ros_camera.py --frames FOLDER --out FILE [--image-topic /camera/image_raw]
        [--compressed] [--decision-topic /wmfc/decisions] [--final-topic /wmfc/final]
        [--timeout 60]

Waits until the node is subscribed to the image topic and the listener to both of the node's
topics (so that no frame and no line is lost), then publishes the folder's .png files in name
order as rgb8 sensor_msgs/Image (--compressed: as sensor_msgs/CompressedImage holding the PNG
file's bytes), header stamps 50 s + i / 10 (10 fps), and waits for the latched final line and the
pair lines it counts.
FILE gets every line received on the decision topic, in order, then the final line. Exit 1 when
the node or the final line did not come within the timeout.
"""
import argparse
import glob
import json
import os
import sys
import threading
import time

import numpy as np
import rospy
from PIL import Image as PilImage
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import String


def stamped(m, i):
    m.header.stamp = rospy.Time(50) + rospy.Duration(0, i * 100_000_000)
    m.header.frame_id = "camera"
    return m


def compressed(path, i):
    m = stamped(CompressedImage(), i)
    m.format = "png"
    with open(path, "rb") as f:
        m.data = f.read()
    return m


def image(path, i):
    rgb = np.asarray(PilImage.open(path).convert("RGB"))
    m = stamped(Image(), i)
    m.height, m.width = rgb.shape[:2]
    m.encoding = "rgb8"
    m.step = m.width * 3
    m.data = rgb.tobytes()
    return m


def wait_for(done, timeout, what):
    end = time.monotonic() + timeout
    while not done():
        if time.monotonic() > end:
            sys.exit(f"ros_camera: {what} within {timeout} s")
        time.sleep(0.01)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", required=True)
    parser.add_argument("--out", required=True)
    parser.add_argument("--image-topic", default="/camera/image_raw")
    parser.add_argument("--compressed", action="store_true")
    parser.add_argument("--decision-topic", default="/wmfc/decisions")
    parser.add_argument("--final-topic", default="/wmfc/final")
    parser.add_argument("--timeout", type=float, default=60)
    a = parser.parse_args()
    paths = sorted(glob.glob(os.path.join(a.frames, "*.png")))
    lines, final = [], []
    lock = threading.Lock()

    def on_decision(m):
        with lock:
            lines.append(m.data)

    def on_final(m):
        with lock:
            final.append(m.data)

    rospy.init_node("camera", anonymous=True, disable_signals=True)
    decisions = rospy.Subscriber(a.decision_topic, String, on_decision, queue_size=1000)
    finals = rospy.Subscriber(a.final_topic, String, on_final, queue_size=10)
    message = compressed if a.compressed else image
    camera = rospy.Publisher(a.image_topic, CompressedImage if a.compressed else Image,
                             queue_size=len(paths) + 1)
    wait_for(lambda: camera.get_num_connections() > 0 and decisions.get_num_connections() > 0 and
             finals.get_num_connections() > 0, a.timeout, "no wmfc node connected")
    for i, path in enumerate(paths):
        camera.publish(message(path, i))
    wait_for(lambda: final, a.timeout, "no final line")
    # The two topics are two connections: the final line may overtake the last pair lines.
    pairs = json.loads(final[0])["pairs"]
    wait_for(lambda: len(lines) >= pairs, a.timeout, f"not all {pairs} pair lines")
    with lock, open(a.out, "w") as out:
        for line in lines + final[:1]:
            out.write(line + "\n")


if __name__ == "__main__":
    main()
