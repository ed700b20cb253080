// Writes the MCAP files (ROS 2 bags) of the MCAP tests with the official @mcap/core writer and
// @foxglove/cdr's CDR serialiser, writers independent of wmfc: seeded frames whose every pixel
// the tests can recompute.
//
//   node write_mcap.mjs OUT.mcap [--frames N] [--width W] [--height H] [--png-dir DIR]
//        [--compression zstd|lz4|none] [--chunk-size BYTES] [--unchunked]
//   node write_mcap.mjs OUT.mcap --from-frames FOLDER --topic TOPIC [--compression ...]
//
// With --from-frames: the folder's .png files in name order, each as one
// sensor_msgs/msg/CompressedImage on TOPIC with its bytes unchanged, header stamps 50 s + i / 10
// (10 fps); nothing else.
//
// Topics (N messages each, header stamps 100 s + i / 10, logged one second later):
//   /camera/image_raw         sensor_msgs/msg/Image rgb8, a row step 8 bytes longer than a row
//   /camera/image_be          sensor_msgs/msg/Image rgb8 in big-endian CDR
//   /camera/image_bgra        sensor_msgs/msg/Image bgra8
//   /camera/image_mono        sensor_msgs/msg/Image mono8 (the red channel)
//   /camera/image/compressed  sensor_msgs/msg/CompressedImage png: the files of --png-dir
//                             (frame_000.png, ...) unchanged; only with --png-dir
//   /camera/image_yuv         sensor_msgs/msg/Image yuv422 (an encoding wmfc does not read)
//   /chatter                  std_msgs/msg/String (not an image)
// Frame i, pixel (y, x), RGB: ((7x + 3y + 11i) mod 256, (x + 5i) mod 256, (5y) mod 256).
// Chunks are compressed with zstd (default), lz4 (frame format) or not at all.
import { CdrWriter } from "@foxglove/cdr";
import zstd from "@foxglove/wasm-zstd";
import { McapWriter } from "@mcap/core";
import lz4 from "lz4js";
import fs from "node:fs";
import path from "node:path";

const IMAGE_DEFINITION = `std_msgs/Header header
uint32 height
uint32 width
string encoding
uint8 is_bigendian
uint32 step
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id`;
const COMPRESSED_DEFINITION = `std_msgs/Header header
string format
uint8[] data
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id`;

function parseArgs(argv) {
  const options = { frames: 5, width: 48, height: 32, compression: "zstd", chunkSize: 64 * 1024,
                    unchunked: false, topic: "/camera/image/compressed" };
  const names = { "--frames": "frames", "--width": "width", "--height": "height",
                  "--png-dir": "pngDir", "--compression": "compression",
                  "--chunk-size": "chunkSize", "--from-frames": "fromFrames", "--topic": "topic" };
  const numeric = new Set(["frames", "width", "height", "chunkSize"]);
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === "--unchunked") {
      options.unchunked = true;
    } else if (names[argv[i]] && i + 1 < argv.length) {
      const key = names[argv[i]];
      options[key] = numeric.has(key) ? Number(argv[++i]) : argv[++i];
    } else if (!options.out) {
      options.out = argv[i];
    } else {
      throw new Error(`unknown argument ${argv[i]}`);
    }
  }
  if (!options.out) throw new Error("usage: write_mcap.mjs OUT.mcap [options]");
  return options;
}

// A file as @mcap/core's IWritable.
class FileWritable {
  constructor(file) { this.fd = fs.openSync(file, "w"); this.offset = 0n; }
  async write(buffer) { fs.writeSync(this.fd, buffer); this.offset += BigInt(buffer.byteLength); }
  position() { return this.offset; }
  close() { fs.closeSync(this.fd); }
}

function compressor(name) {
  if (name === "zstd") return (data) => ({ compression: "zstd", compressedData: zstd.compress(data, 3) });
  if (name === "lz4") return (data) => ({ compression: "lz4", compressedData: lz4.compress(data) });
  if (name === "none") return undefined;
  throw new Error(`unknown compression ${name}`);
}

function header(writer, stampNs) {
  writer.int32(Number(stampNs / 1_000_000_000n));
  writer.uint32(Number(stampNs % 1_000_000_000n));
  writer.string("camera");
}

// Pixel rows of `channels` bytes each, `pad` zero bytes after each row.
function rawImage(pixels, width, height, channels, encoding, stampNs, pad, kind) {
  const writer = new CdrWriter({ kind });
  header(writer, stampNs);
  writer.uint32(height);
  writer.uint32(width);
  writer.string(encoding);
  writer.uint8(0);
  const step = width * channels + pad;
  writer.uint32(step);
  const data = new Uint8Array(step * height);
  for (let y = 0; y < height; ++y) {
    data.set(pixels.subarray(y * width * channels, (y + 1) * width * channels), y * step);
  }
  writer.uint8Array(data, true);
  return writer.data;
}

function compressedImage(bytes, format, stampNs) {
  const writer = new CdrWriter();
  header(writer, stampNs);
  writer.string(format);
  writer.uint8Array(bytes, true);
  return writer.data;
}

function stringMessage(text) {
  const writer = new CdrWriter();
  writer.string(text);
  return writer.data;
}

// Frame i as RGB, and re-ordered or reduced as another encoding asks.
function frame(i, width, height) {
  const rgb = new Uint8Array(width * height * 3);
  for (let y = 0; y < height; ++y) {
    for (let x = 0; x < width; ++x) {
      const p = (y * width + x) * 3;
      rgb[p] = (7 * x + 3 * y + 11 * i) % 256;
      rgb[p + 1] = (x + 5 * i) % 256;
      rgb[p + 2] = (5 * y) % 256;
    }
  }
  return rgb;
}

function convert(rgb, pick) {
  const n = rgb.length / 3;
  const width = pick(0, 0, 0, 0).length;
  const out = new Uint8Array(n * width);
  for (let p = 0; p < n; ++p) out.set(pick(rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]), p * width);
  return out;
}

async function main() {
  const options = parseArgs(process.argv.slice(2));
  await zstd.isLoaded;
  const writable = new FileWritable(options.out);
  const writer = new McapWriter({ writable, useChunks: !options.unchunked,
                                  chunkSize: options.chunkSize,
                                  compressChunk: compressor(options.compression) });
  await writer.start({ profile: "ros2", library: "wmfc tests: @mcap/core" });
  const schema = async (name, definition) =>
    writer.registerSchema({ name, encoding: "ros2msg", data: new TextEncoder().encode(definition) });
  const imageSchema = await schema("sensor_msgs/msg/Image", IMAGE_DEFINITION);
  const compressedSchema = await schema("sensor_msgs/msg/CompressedImage", COMPRESSED_DEFINITION);
  const channel = async (topic, schemaId) =>
    writer.registerChannel({ topic, schemaId, messageEncoding: "cdr", metadata: new Map() });
  let sequence = 0;
  const add = async (channelId, stampNs, logNs, data) =>
    writer.addMessage({ channelId, sequence: sequence++, logTime: logNs, publishTime: logNs, data });

  if (options.fromFrames) {
    const files = fs.readdirSync(options.fromFrames).filter((f) => f.endsWith(".png")).sort();
    const id = await channel(options.topic, compressedSchema);
    for (const [i, file] of files.entries()) {
      const stamp = 50_000_000_000n + BigInt(i) * 100_000_000n;
      const bytes = fs.readFileSync(path.join(options.fromFrames, file));
      await add(id, stamp, stamp, compressedImage(bytes, "png", stamp));
    }
  } else {
    const raw = await channel("/camera/image_raw", imageSchema);
    const be = await channel("/camera/image_be", imageSchema);
    const bgra = await channel("/camera/image_bgra", imageSchema);
    const mono = await channel("/camera/image_mono", imageSchema);
    const png = options.pngDir ? await channel("/camera/image/compressed", compressedSchema) : 0;
    const yuv = await channel("/camera/image_yuv", imageSchema);
    const chatterSchema = await schema("std_msgs/msg/String", "string data");
    const chatter = await channel("/chatter", chatterSchema);
    const pngFiles = options.pngDir
      ? fs.readdirSync(options.pngDir).filter((f) => f.endsWith(".png")).sort() : [];
    const { width: w, height: h } = options;
    for (let i = 0; i < options.frames; ++i) {
      const stamp = 100_000_000_000n + BigInt(i) * 100_000_000n;
      const logged = stamp + 1_000_000_000n;
      const rgb = frame(i, w, h);
      await add(raw, stamp, logged, rawImage(rgb, w, h, 3, "rgb8", stamp, 8, 1));
      await add(be, stamp, logged, rawImage(rgb, w, h, 3, "rgb8", stamp, 0, 0));
      await add(bgra, stamp, logged,
                rawImage(convert(rgb, (r, g, b) => [b, g, r, 255]), w, h, 4, "bgra8", stamp, 0, 1));
      await add(mono, stamp, logged,
                rawImage(convert(rgb, (r) => [r]), w, h, 1, "mono8", stamp, 0, 1));
      if (options.pngDir) {
        const bytes = fs.readFileSync(path.join(options.pngDir, pngFiles[i]));
        await add(png, stamp, logged, compressedImage(bytes, "png", stamp));
      }
      await add(yuv, stamp, logged,
                rawImage(convert(rgb, (r, g) => [r, g]), w, h, 2, "yuv422", stamp, 0, 1));
      await add(chatter, stamp, logged, stringMessage(`frame ${i}`));
    }
  }
  await writer.end();
  writable.close();
}

main().catch((error) => {
  console.error(`write_mcap.mjs: ${error.message}`);
  process.exit(1);
});
