#!/usr/bin/env python3
"""Converts NVIDIA's Cosmos-0.1-Tokenizer-CI16x16 TorchScript files into the weights file wmfc reads.

    python3 scripts/convert_cosmos.py encoder.jit decoder.jit cosmos_ci16x16.safetensors

Run it wherever the weights are (any PyTorch >= 1.13; wmfc is not needed). NVIDIA releases the
tokenizer as two TorchScript files traced in bfloat16 on CUDA by PyTorch 2.x, which LibTorch 1.13
cannot be asked to load; this script reads only their state dicts (on the CPU) and writes:

  the safetensors layout (8-byte little-endian header length, JSON header, raw data), every tensor
  float32, named as the reference's state dict (encoder.*, quant_conv.* from encoder.jit;
  post_quant_conv.*, decoder.* from decoder.jit), the patcher's buffers (wavelets, _arange)
  dropped, and the metadata format "wmfc-cosmos-weights", format_version "1", architecture (the
  JSON wmfc's CosmosOptions reads), source (the two input files).

Before anything is written, every name and shape is checked against the architecture (CI16x16, or
--architecture JSON for a reduced test configuration): a missing, extra or misshapen tensor stops
the script with a message naming the file and the tensor. The output appears atomically (a
temporary file in the same folder, renamed). Then in the experiment config:

    tokenizer:
      backend: cosmos
      cosmos: {weights: cosmos_ci16x16.safetensors}
"""
import argparse
import json
import os
import struct
import sys
import tempfile

FORMAT = "wmfc-cosmos-weights"
FORMAT_VERSION = 1
# Cosmos-0.1-Tokenizer-CI16x16: the reference's `continuous_image` configuration.
CI16X16 = {"channels": 128, "channels_mult": [2, 4, 4], "latent_channels": 16,
           "num_res_blocks": 2, "patch_size": 4, "spatial_compression": 16, "z_channels": 16}
PATCH_CHANNELS = 48  # 3 colours x 4 x 4 Haar coefficients
RESAMPLINGS = 2      # log2(spatial_compression) - log2(patch_size)


class ConversionError(Exception):
    pass


def architecture_json(arch):
    """Canonical text (sorted keys, no spaces), the same as wmfc's CosmosOptions::to_json."""
    return json.dumps(arch, sort_keys=True, separators=(",", ":"))


def expected_shapes(arch):
    """Every parameter of the architecture, {name: shape}, in the reference's state-dict order
    (encoder, decoder, quant_conv, post_quant_conv; the decoder's levels finest first)."""
    ch, mult, blocks = arch["channels"], arch["channels_mult"], arch["num_res_blocks"]
    z, latent = arch["z_channels"], arch["latent_channels"]

    def conv(d, name, cin, cout, k):
        d[name + ".weight"] = [cout, cin, k, k]
        d[name + ".bias"] = [cout]

    def norm(d, name, c):
        d[name + ".weight"] = [c]
        d[name + ".bias"] = [c]

    def resnet(d, name, cin, cout):
        norm(d, name + ".norm1", cin)
        conv(d, name + ".conv1", cin, cout, 3)
        norm(d, name + ".norm2", cout)
        conv(d, name + ".conv2", cout, cout, 3)
        if cin != cout:
            conv(d, name + ".nin_shortcut", cin, cout, 1)

    def mid(d, name, c):
        resnet(d, name + ".block_1", c, c)
        norm(d, name + ".attn_1.norm", c)
        for part in ("q", "k", "v", "proj_out"):
            conv(d, name + ".attn_1." + part, c, c, 1)
        resnet(d, name + ".block_2", c, c)

    out = {}
    conv(out, "encoder.conv_in", PATCH_CHANNELS, ch, 3)
    width = ch
    for level, m in enumerate(mult):
        for b in range(blocks):
            resnet(out, f"encoder.down.{level}.block.{b}", width, ch * m)
            width = ch * m
        if level < RESAMPLINGS:
            conv(out, f"encoder.down.{level}.downsample.conv", width, width, 3)
    mid(out, "encoder.mid", width)
    norm(out, "encoder.norm_out", width)
    conv(out, "encoder.conv_out", width, z, 3)

    width = ch * mult[-1]
    conv(out, "decoder.conv_in", z, width, 3)
    mid(out, "decoder.mid", width)
    levels = {}  # built deepest first, as the widths flow; listed finest first
    for level in reversed(range(len(mult))):
        d = levels[level] = {}
        for b in range(blocks + 1):
            resnet(d, f"decoder.up.{level}.block.{b}", width, ch * mult[level])
            width = ch * mult[level]
        if level >= len(mult) - RESAMPLINGS:
            conv(d, f"decoder.up.{level}.upsample.conv", width, width, 3)
    for level in range(len(mult)):
        out.update(levels[level])
    norm(out, "decoder.norm_out", width)
    conv(out, "decoder.conv_out", width, PATCH_CHANNELS, 3)

    conv(out, "quant_conv", z, latent, 1)
    conv(out, "post_quant_conv", latent, z, 1)
    return out


def is_patcher_buffer(name):
    return name.startswith(("encoder.patcher.", "decoder.unpatcher."))


def read_state_dict(path):
    import torch
    if not os.path.isfile(path):
        raise ConversionError(f"{path}: no such file")
    try:
        module = torch.jit.load(path, map_location="cpu")
    except Exception as e:  # a damaged or non-TorchScript file
        raise ConversionError(f"{path}: not a readable TorchScript file: {e}")
    return {name: t for name, t in module.state_dict().items() if not is_patcher_buffer(name)}


def check(tensors, sources, arch):
    """ConversionError naming the file and the first missing, unexpected or misshapen tensor."""
    expected = expected_shapes(arch)
    for name, shape in expected.items():
        if name not in tensors:
            part = sources["decoder" if name.startswith(("decoder.", "post_quant_conv.")) else "encoder"]
            raise ConversionError(f"{part}: tensor '{name}' is missing")
        if list(tensors[name].shape) != shape:
            raise ConversionError(f"{sources[tensors[name].origin]}: tensor '{name}' has shape "
                                  f"{list(tensors[name].shape)}, expected {shape}")
    for name, t in tensors.items():
        if name not in expected:
            raise ConversionError(f"{sources[t.origin]}: unexpected tensor '{name}' "
                                  f"(shape {list(t.shape)})")


class Entry:
    """A tensor's float32 little-endian bytes and shape, and which input it came from."""

    def __init__(self, shape, data, origin, dtype="F32"):
        self.shape, self.data, self.origin, self.dtype = list(shape), data, origin, dtype


def entry_of(tensor, origin, dtype="F32"):
    import torch
    torch_dtype = {"F32": torch.float32, "F64": torch.float64, "BF16": torch.bfloat16,
                   "F16": torch.float16}[dtype]
    t = tensor.detach().to("cpu", torch_dtype).contiguous()
    # bytes through a same-width integer view: numpy has no bfloat16
    as_int = {1: torch.uint8, 2: torch.int16, 4: torch.int32, 8: torch.int64}[t.element_size()]
    data = t.view(as_int).numpy().astype("<i%d" % t.element_size()).tobytes()
    return Entry(t.shape, data, origin, dtype)


def write_tensor_file(path, entries, metadata):
    """The safetensors layout, atomically: names sorted, data 8-byte aligned, as wmfc writes it."""
    header, offset = {}, 0
    for name in sorted(entries):
        e = entries[name]
        header[name] = {"dtype": e.dtype, "shape": e.shape, "data_offsets": [offset, offset + len(e.data)]}
        offset += len(e.data)
    header["__metadata__"] = metadata
    text = json.dumps(header, sort_keys=True, separators=(",", ":")).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(struct.pack("<Q", len(text)))
            f.write(text)
            for name in sorted(entries):
                f.write(entries[name].data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp's 0600 would make the file private
        os.replace(tmp, path)
    except BaseException:
        os.unlink(tmp)
        raise


def convert(encoder_path, decoder_path, out_path, arch):
    sources = {"encoder": encoder_path, "decoder": decoder_path}
    tensors = {}
    for origin, path in sources.items():
        for name, t in read_state_dict(path).items():
            if name in tensors:
                raise ConversionError(f"{path}: tensor '{name}' is also in {sources['encoder']}")
            tensors[name] = entry_of(t, origin)
    check(tensors, sources, arch)
    metadata = {"format": FORMAT, "format_version": str(FORMAT_VERSION),
                "architecture": architecture_json(arch),
                "source": f"{os.path.basename(encoder_path)} + {os.path.basename(decoder_path)}"}
    write_tensor_file(out_path, tensors, metadata)
    return len(tensors), sum(len(e.data) for e in tensors.values()) // 4


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("encoder", help="NVIDIA's encoder.jit")
    parser.add_argument("decoder", help="NVIDIA's decoder.jit")
    parser.add_argument("out", help="the weights file to write (e.g. cosmos_ci16x16.safetensors)")
    parser.add_argument("--architecture", default=architecture_json(CI16X16),
                        help="the architecture as JSON (default: CI16x16, %(default)s)")
    args = parser.parse_args()
    try:
        import torch  # noqa: F401
    except ImportError:
        sys.exit("convert_cosmos.py needs PyTorch >= 1.13 (pip install torch)")
    try:
        arch = json.loads(args.architecture)
        if set(arch) != set(CI16X16):
            raise ConversionError(f"--architecture: expected the keys {sorted(CI16X16)}, got {sorted(arch)}")
        if arch["patch_size"] != 4 or arch["spatial_compression"] != 16:
            raise ConversionError("--architecture: wmfc runs patch_size 4, spatial_compression 16 only")
        count, parameters = convert(args.encoder, args.decoder, args.out, arch)
    except (ConversionError, json.JSONDecodeError) as e:
        sys.exit(f"convert_cosmos.py: {e}")
    print(f"wrote {args.out}: {count} tensors, {parameters:,} parameters (float32)")


if __name__ == "__main__":
    main()
