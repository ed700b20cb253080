#!/usr/bin/python3
"""Regenerates every fixture of wmfc's Cosmos tests from a checkout of the reference.

    /usr/bin/python3 scripts/make_cosmos_fixtures.py PATH_TO_COSMOS_TOKENIZER_CHECKOUT

PATH is a checkout of NVIDIA/Cosmos-Tokenizer (Apache-2.0; the folder that holds
cosmos_tokenizer/). The reference runs from there, outside the project: wmfc holds none of its
code, only the data below that it produced. Needs Debian's python3-torch (PyTorch 1.13); the
reference's einops and loguru imports are stubbed (the code paths used need neither).

Writes tests/models/data/:
  cosmos_ci16x16_parameters.txt        the full CI16x16 state dict of the reference: name and shape
                                       per line in its order, and the encoder/decoder totals
  cosmos_reduced_weights.safetensors   a reduced-width model of the same structure (channels 32,
                                       channels_mult [1,1,2], 2 res blocks, z/latent 16), seeded
                                       random weights (norm affines too) rounded to bfloat16 and
                                       stored so, in the weights-file layout wmfc reads
  cosmos_reduced_golden.safetensors    the reference's outputs for a seeded input [2,3,32,48]:
                                       input, patched, latent, reconstruction in float64 (the
                                       model in float64) and *_f32 (the model in float32)
  cosmos_ci16x16_flops.txt             the arithmetic of the reference's CI16x16 encode and decode of
                                       one 256x144 frame as PyTorch's profiler counts it
                                       (aten::conv2d and aten::bmm), for `wmfc bench models`
  cosmos_tiny_encoder.jit, cosmos_tiny_decoder.jit
                                       TorchScript traced from the reference's encoder_jit() and
                                       decoder_jit(), weights in bfloat16 (as NVIDIA's), for a tiny
                                       model (channels 32, channels_mult [1,1], 1 res block): the
                                       converter's test input
"""
import os
import sys
import types

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import convert_cosmos as cc  # noqa: E402  (the weights-file layout and architecture names)

OUT = os.path.join(HERE, "..", "tests", "models", "data")
REDUCED = dict(cc.CI16X16, channels=32, channels_mult=[1, 1, 2])
TINY = dict(cc.CI16X16, channels=32, channels_mult=[1, 1], num_res_blocks=1)


def stub_modules():
    """The reference imports einops and loguru at module level; neither is used on these paths."""
    einops = types.ModuleType("einops")
    einops.__getattr__ = lambda name: None
    sys.modules["einops"] = einops
    loguru = types.ModuleType("loguru")
    loguru.logger = types.SimpleNamespace(info=lambda *a, **k: None, debug=lambda *a, **k: None)
    sys.modules["loguru"] = loguru


def reference_model(checkout, arch):
    sys.path.insert(0, os.path.abspath(checkout))
    from cosmos_tokenizer.networks import TokenizerConfigs, TokenizerModels
    config = dict(TokenizerConfigs.CI.value)
    for key in ("channels", "channels_mult", "num_res_blocks", "z_channels", "latent_channels",
                "patch_size", "spatial_compression"):
        config[key] = arch[key]
    return TokenizerModels.CI.value(**config).eval()


def randomize(model, seed):
    """Default-initialised convolutions, perturbed norm affines, every value rounded to bfloat16
    (exact in float32 and float64, so both precisions run the same weights)."""
    torch.manual_seed(seed)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if ".norm" in name or "norm_out" in name or name.endswith("attn_1.norm.weight"):
                base = 1.0 if name.endswith(".weight") else 0.0
                p.copy_(base + 0.2 * torch.randn_like(p))
            else:
                p.copy_(p + 0.02 * torch.randn_like(p))
            p.copy_(p.to(torch.bfloat16).to(p.dtype))


def write_parameters(checkout):
    model = reference_model(checkout, cc.CI16X16)
    sd = model.state_dict()
    encoder = sum(t.numel() for n, t in sd.items() if n.startswith(("encoder.", "quant_conv.")))
    decoder = sum(t.numel() for n, t in sd.items() if n.startswith(("decoder.", "post_quant_conv.")))
    lines = ["# Cosmos-0.1-Tokenizer-CI16x16 state dict of the reference (scripts/make_cosmos_fixtures.py)",
             f"# encoder {encoder} decoder {decoder} total {encoder + decoder}"]
    lines += [f"{name} {','.join(str(s) for s in t.shape)}" for name, t in sd.items()]
    with open(os.path.join(OUT, "cosmos_ci16x16_parameters.txt"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"CI16x16: {len(sd)} tensors, encoder {encoder:,}, decoder {decoder:,}")


def weights_metadata(arch, source):
    return {"format": cc.FORMAT, "format_version": str(cc.FORMAT_VERSION),
            "architecture": cc.architecture_json(arch), "source": source}


def write_reduced(checkout):
    model = reference_model(checkout, REDUCED)
    randomize(model, seed=35)
    sd = model.state_dict()
    assert list((n, list(t.shape)) for n, t in sd.items()) == list(cc.expected_shapes(REDUCED).items())
    cc.write_tensor_file(os.path.join(OUT, "cosmos_reduced_weights.safetensors"),
                         {n: cc.entry_of(t, "reference", "BF16") for n, t in sd.items()},
                         weights_metadata(REDUCED, "reference, seeded random weights (seed 35)"))
    torch.manual_seed(1)
    images = torch.rand(2, 3, 32, 48, dtype=torch.float64) * 2 - 1
    golden = {}
    for dtype, suffix, kind in ((torch.float64, "", "F64"), (torch.float32, "_f32", "F32")):
        m = model.to(dtype)
        x = images.to(dtype)
        with torch.no_grad():
            patched = m.encoder.patcher(x)
            latent, _ = m.encode(x)
            reconstruction = m.decode(latent)
        for name, t in (("patched", patched), ("latent", latent), ("reconstruction", reconstruction)):
            golden[name + suffix] = cc.entry_of(t, "reference", kind)
    golden["input"] = cc.entry_of(images, "reference", "F64")
    cc.write_tensor_file(os.path.join(OUT, "cosmos_reduced_golden.safetensors"), golden,
                         {"architecture": cc.architecture_json(REDUCED)})
    print(f"reduced: {sum(t.numel() for t in sd.values()):,} parameters, latent "
          f"{list(latent.shape)}, |reconstruction| max {reconstruction.abs().max():.3f}")


def write_flops(checkout):
    model = reference_model(checkout, cc.CI16X16)
    x = torch.rand(1, 3, 144, 256) * 2 - 1
    counted = {}
    with torch.no_grad():
        for what, run in (("encode", lambda: model.encode(x)[0]),
                          ("decode", lambda: model.decode(torch.zeros(1, 16, 9, 16)))):
            with torch.profiler.profile(with_flops=True) as prof:
                run()
            counted[what] = sum(e.flops for e in prof.key_averages()
                                if e.key in ("aten::conv2d", "aten::bmm"))
    with open(os.path.join(OUT, "cosmos_ci16x16_flops.txt"), "w") as f:
        f.write("# FLOP of one 256x144 frame (aten::conv2d + aten::bmm, PyTorch profiler), "
                "scripts/make_cosmos_fixtures.py\n")
        f.write(f"encode {counted['encode']}\ndecode {counted['decode']}\n")
    print(f"CI16x16 at 256x144: encode {counted['encode'] / 1e9:.2f} GFLOP, "
          f"decode {counted['decode'] / 1e9:.2f} GFLOP")


def write_tiny_jit(checkout):
    model = reference_model(checkout, TINY)
    randomize(model, seed=36)
    x = torch.rand(1, 3, 32, 32).mul(2).sub(1)
    with torch.no_grad():
        # Traced in float32 (PyTorch 1.13 has no CPU bfloat16 reflection pad), then cast.
        latent = model.encoder_jit()(x)[0]
        encoder = torch.jit.trace(model.encoder_jit(), x, check_trace=False)
        decoder = torch.jit.trace(model.decoder_jit(), latent, check_trace=False)
        encoder, decoder = encoder.to(torch.bfloat16), decoder.to(torch.bfloat16)
    encoder.save(os.path.join(OUT, "cosmos_tiny_encoder.jit"))
    decoder.save(os.path.join(OUT, "cosmos_tiny_decoder.jit"))
    print(f"tiny: {sum(t.numel() for t in model.state_dict().values()):,} parameters traced")


def main():
    if len(sys.argv) != 2 or not os.path.isdir(os.path.join(sys.argv[1], "cosmos_tokenizer")):
        sys.exit(__doc__)
    stub_modules()
    os.makedirs(OUT, exist_ok=True)
    write_parameters(sys.argv[1])
    write_reduced(sys.argv[1])
    write_flops(sys.argv[1])
    write_tiny_jit(sys.argv[1])


if __name__ == "__main__":
    main()
