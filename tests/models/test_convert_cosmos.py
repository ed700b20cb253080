"""scripts/convert_cosmos.py on TorchScript files traced from the reference (tests/models/data,
written by scripts/make_cosmos_fixtures.py): a tiny model of the CI16x16 structure whose weights
are bfloat16, as NVIDIA's are. Run by ctest under Debian's python3 with python3-torch."""
import json
import os
import struct
import subprocess
import sys
import tempfile
import unittest

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")
SCRIPT = os.path.join(ROOT, "scripts", "convert_cosmos.py")
DATA = os.path.join(HERE, "data")
ENCODER = os.path.join(DATA, "cosmos_tiny_encoder.jit")
DECODER = os.path.join(DATA, "cosmos_tiny_decoder.jit")
TINY = {"channels": 32, "channels_mult": [1, 1], "latent_channels": 16, "num_res_blocks": 1,
        "patch_size": 4, "spatial_compression": 16, "z_channels": 16}
TINY_JSON = json.dumps(TINY, sort_keys=True, separators=(",", ":"))

sys.path.insert(0, os.path.join(ROOT, "scripts"))
import convert_cosmos  # noqa: E402


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)


def read_tensor_file(path):
    """An independent reader of the safetensors layout: {name: (dtype, shape, bytes)}, metadata."""
    with open(path, "rb") as f:
        blob = f.read()
    (size,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8:8 + size])
    metadata = header.pop("__metadata__")
    data = blob[8 + size:]
    return {name: (e["dtype"], e["shape"], data[e["data_offsets"][0]:e["data_offsets"][1]])
            for name, e in header.items()}, metadata


class Converter(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.out = os.path.join(self.tmp.name, "tiny.safetensors")

    def tearDown(self):
        self.tmp.cleanup()

    def test_converts_the_traced_reference(self):
        r = run(ENCODER, DECODER, self.out, "--architecture", TINY_JSON)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("wrote " + self.out + ": 124 tensors, 269,472 parameters (float32)", r.stdout)
        tensors, metadata = read_tensor_file(self.out)
        self.assertEqual(metadata, {"format": "wmfc-cosmos-weights", "format_version": "1",
                                    "architecture": TINY_JSON,
                                    "source": "cosmos_tiny_encoder.jit + cosmos_tiny_decoder.jit"})
        reference = {}
        for path in (ENCODER, DECODER):
            reference.update(torch.jit.load(path).state_dict())
        dropped = sorted(n for n in reference if "patcher" in n)
        self.assertEqual(dropped, ["decoder.unpatcher._arange", "decoder.unpatcher.wavelets",
                                   "encoder.patcher._arange", "encoder.patcher.wavelets"])
        self.assertEqual(sorted(tensors), sorted(n for n in reference if "patcher" not in n))
        expected = convert_cosmos.expected_shapes(TINY)
        self.assertEqual(sorted(expected), sorted(tensors))
        # encoder.jit holds the encoder's tensors, decoder.jit the decoder's, in the model's order.
        self.assertEqual([n for n in expected if n.startswith("encoder.")],
                         [n for n in torch.jit.load(ENCODER).state_dict() if "patcher" not in n
                          and n.startswith("encoder.")])
        for name, (dtype, shape, data) in tensors.items():
            self.assertEqual(dtype, "F32", name)
            self.assertEqual(shape, list(reference[name].shape), name)
            self.assertEqual(reference[name].dtype, torch.bfloat16, name)
            values = torch.frombuffer(bytearray(data), dtype=torch.float32).reshape(shape)
            self.assertTrue(torch.equal(values, reference[name].float()), name)  # bf16 → f32 exact
        self.assertEqual(os.listdir(self.tmp.name), ["tiny.safetensors"])  # no temporary left

    def test_refuses_a_missing_tensor_and_writes_nothing(self):
        # A "decoder" holding only post_quant_conv: decoder.* is missing.
        partial = os.path.join(self.tmp.name, "partial.jit")
        module = torch.nn.Module()
        module.post_quant_conv = torch.nn.Conv2d(16, 16, 1)
        torch.jit.script(module).save(partial)
        r = run(ENCODER, partial, self.out, "--architecture", TINY_JSON)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(f"convert_cosmos.py: {partial}: tensor 'decoder.conv_in.weight' is missing",
                      r.stderr)
        r = run(ENCODER, ENCODER, self.out, "--architecture", TINY_JSON)
        self.assertIn(f"convert_cosmos.py: {ENCODER}: tensor 'encoder.conv_in.weight' is also in "
                      f"{ENCODER}", r.stderr)
        self.assertEqual(sorted(os.listdir(self.tmp.name)), ["partial.jit"])

    def test_refuses_another_architecture(self):
        r = run(ENCODER, DECODER, self.out)  # CI16x16 expected, the tiny model given
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(f"convert_cosmos.py: {ENCODER}: tensor 'encoder.conv_in.weight' has shape "
                      "[32, 48, 3, 3], expected [128, 48, 3, 3]", r.stderr)
        self.assertEqual(os.listdir(self.tmp.name), [])

    def test_refuses_a_file_that_is_not_torchscript(self):
        bad = os.path.join(self.tmp.name, "bad.jit")
        with open(bad, "wb") as f:
            f.write(b"not a zip")
        r = run(bad, DECODER, self.out, "--architecture", TINY_JSON)
        self.assertNotEqual(r.returncode, 0)
        self.assertIn(f"convert_cosmos.py: {bad}: not a readable TorchScript file", r.stderr)
        r = run(os.path.join(self.tmp.name, "absent.jit"), DECODER, self.out)
        self.assertIn("absent.jit: no such file", r.stderr)

    def test_ci16x16_names_are_the_references(self):
        expected = convert_cosmos.expected_shapes(convert_cosmos.CI16X16)
        with open(os.path.join(DATA, "cosmos_ci16x16_parameters.txt")) as f:
            lines = [line.split() for line in f if not line.startswith("#")]
        self.assertEqual([(n, [int(s) for s in shape.split(",")]) for n, shape in lines],
                         list(expected.items()))
        encoder = sum(torch.Size(s).numel() for n, s in expected.items()
                      if n.startswith(("encoder.", "quant_conv.")))
        decoder = sum(torch.Size(s).numel() for n, s in expected.items()
                      if n.startswith(("decoder.", "post_quant_conv.")))
        self.assertEqual((encoder, decoder), (33513632, 47995456))


if __name__ == "__main__":
    unittest.main()
