#!/usr/bin/python3
"""Writes the ROS 1 bag of the ROS bag tests with Debian's python3-rosbag, a writer independent
of wmfc: seeded frames whose every pixel the tests can recompute.

    tests/core/write_ros_bag.py OUT.bag [--frames N] [--width W] [--height H]
    tests/core/write_ros_bag.py OUT.bag --from-frames FOLDER --topic TOPIC

With --from-frames: the folder's .png files in name order, each as one sensor_msgs/
CompressedImage on TOPIC with its bytes unchanged, stamps 50 s + i / 10 (10 fps); nothing else.

Topics (N messages each, header stamps 100 s + i / 10, recorded one second later):
  /camera/image_raw         sensor_msgs/Image rgb8, a row step 8 bytes longer than a row
  /camera/image_bgra        sensor_msgs/Image bgra8
  /camera/image_mono        sensor_msgs/Image mono8 (the red channel)
  /camera/image/compressed  sensor_msgs/CompressedImage png (lossless: the raw frames exactly)
  /camera/image/jpeg        sensor_msgs/CompressedImage jpeg (quality 95)
  /camera/image_yuv         sensor_msgs/Image yuv422 (an encoding wmfc does not read)
  /chatter                  std_msgs/String (not an image)
Frame i, pixel (y, x), RGB: ((7x + 3y + 11i) mod 256, (x + 5i) mod 256, (5y) mod 256).
"""
import argparse
import glob
import io
import os

import numpy as np
import rosbag
import rospy
from PIL import Image as PilImage
from sensor_msgs.msg import CompressedImage, Image
from std_msgs.msg import String


def frame(i, width, height):
    y, x = np.mgrid[0:height, 0:width]
    rgb = np.stack([(7 * x + 3 * y + 11 * i) % 256, (x + 5 * i) % 256, (5 * y) % 256], axis=-1)
    return rgb.astype(np.uint8)


def raw(rgb, encoding, stamp, pad=0):
    m = Image()
    m.header.stamp = stamp
    m.height, m.width = rgb.shape[:2]
    m.encoding = encoding
    channels = 1 if rgb.ndim == 2 else rgb.shape[2]
    m.step = m.width * channels + pad
    rows = rgb.reshape(m.height, m.width * channels)
    m.data = np.concatenate([rows, np.zeros((m.height, pad), np.uint8)], axis=1).tobytes()
    return m


def compressed(rgb, fmt, stamp):
    m = CompressedImage()
    m.header.stamp = stamp
    m.format = fmt
    out = io.BytesIO()
    PilImage.fromarray(rgb).save(out, format="PNG" if fmt == "png" else "JPEG", quality=95)
    m.data = out.getvalue()
    return m


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("out")
    parser.add_argument("--frames", type=int, default=5)
    parser.add_argument("--width", type=int, default=48)
    parser.add_argument("--height", type=int, default=32)
    parser.add_argument("--from-frames")
    parser.add_argument("--topic", default="/camera/image/compressed")
    a = parser.parse_args()
    if a.from_frames:
        with rosbag.Bag(a.out, "w") as bag:
            for i, path in enumerate(sorted(glob.glob(os.path.join(a.from_frames, "*.png")))):
                m = CompressedImage()
                m.header.stamp = rospy.Time(50) + rospy.Duration(0, i * 100_000_000)
                m.format = "png"
                with open(path, "rb") as f:
                    m.data = f.read()
                bag.write(a.topic, m, m.header.stamp)
        return
    with rosbag.Bag(a.out, "w") as bag:
        for i in range(a.frames):
            stamp = rospy.Time(100) + rospy.Duration(0, i * 100_000_000)
            recorded = stamp + rospy.Duration(1)
            rgb = frame(i, a.width, a.height)
            bgra = np.concatenate([rgb[..., ::-1], np.full(rgb.shape[:2] + (1,), 255, np.uint8)],
                                  axis=-1)
            bag.write("/camera/image_raw", raw(rgb, "rgb8", stamp, pad=8), recorded)
            bag.write("/camera/image_bgra", raw(bgra, "bgra8", stamp), recorded)
            bag.write("/camera/image_mono", raw(rgb[..., 0].copy(), "mono8", stamp), recorded)
            bag.write("/camera/image/compressed", compressed(rgb, "png", stamp), recorded)
            bag.write("/camera/image/jpeg", compressed(rgb, "jpeg", stamp), recorded)
            bag.write("/camera/image_yuv", raw(rgb[..., :2].copy(), "yuv422", stamp), recorded)
            bag.write("/chatter", String(data=f"frame {i}"), recorded)


if __name__ == "__main__":
    main()
