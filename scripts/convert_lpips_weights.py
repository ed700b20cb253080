#!/usr/bin/env python3
"""Converts the public LPIPS v0.1 weights into wmfc's LPIPS weight file (format version 1).

wmfc's `lpips` perceptual backend (loss.perceptual.backend: lpips) runs AlexNet or VGG16 with the
LPIPS "lin" layers in C++ and reads their weights from one file: a `torch.save`d dict

    "kind"                 "wmfc-lpips-weights"
    "format_version"       1
    "net"                  "alex" | "vgg"
    "features.<i>.weight"  torchvision's alexnet()/vgg16() `features` convolutions, float32
    "features.<i>.bias"    (i = 0, 3, 6, 8, 10 for alex; 0, 2, 5, ..., 28 for vgg, up to relu5_3)
    "lin.<k>.weight"       the LPIPS lin layer of tap k, [1, C_k, 1, 1], float32 (k = 0..4)

This script needs PyTorch (and, for --from-torchvision, torchvision); wmfc itself does not, and
none is installed on the machine wmfc was developed on, so the script is untested there. Run it
once wherever PyTorch is available and copy the output file over.

Two sources, same result:

  1. The `lpips` pip package (its LPIPS model holds the trunk and the lin layers):
       python3 convert_lpips_weights.py --net alex --out lpips_alex.pt

  2. The LPIPS repository's lin weights (lpips/weights/v0.1/alex.pth or vgg.pth) plus the
     torchvision ImageNet trunk:
       python3 convert_lpips_weights.py --net vgg --lin vgg.pth --from-torchvision --out lpips_vgg.pt

Then in the experiment config:
    loss:
      perceptual: {backend: lpips, lpips_net: alex, lpips_weights: lpips_alex.pt}
"""
import argparse
import re
import sys

# Convolutions of torchvision's `features` used by LPIPS (up to the last tapped ReLU).
CONVS = {
    "alex": [0, 3, 6, 8, 10],
    "vgg": [0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28],
}


def from_lpips_package(net):
    import lpips  # pip install lpips

    model = lpips.LPIPS(net=net, version="0.1", pretrained=True, pnet_rand=False)
    weights = {}
    for key, value in model.state_dict().items():
        # net.slice<s>.<i>.weight keeps torchvision's index i; lin<k>.model.1.weight is the 1x1 conv.
        m = re.fullmatch(r"net\.slice\d+\.(\d+)\.(weight|bias)", key)
        if m:
            weights[f"features.{m.group(1)}.{m.group(2)}"] = value
            continue
        m = re.fullmatch(r"lin(\d+)\.model\.1\.weight", key)
        if m:
            weights[f"lin.{m.group(1)}.weight"] = value
    return weights


def from_torchvision(net, lin_file):
    import torch
    import torchvision

    if net == "alex":
        trunk = torchvision.models.alexnet(weights=torchvision.models.AlexNet_Weights.IMAGENET1K_V1)
    else:
        trunk = torchvision.models.vgg16(weights=torchvision.models.VGG16_Weights.IMAGENET1K_V1)
    weights = {}
    for key, value in trunk.features.state_dict().items():
        index = int(key.split(".")[0])
        if index in CONVS[net]:
            weights[f"features.{key}"] = value
    for key, value in torch.load(lin_file, map_location="cpu").items():
        m = re.fullmatch(r"lin(\d+)\.model\.1\.weight", key)
        if m:
            weights[f"lin.{m.group(1)}.weight"] = value
    return weights


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--net", choices=["alex", "vgg"], required=True)
    parser.add_argument("--out", required=True, help="the wmfc LPIPS weight file to write")
    parser.add_argument("--from-torchvision", action="store_true",
                        help="trunk from torchvision, lin layers from --lin (else: the lpips package)")
    parser.add_argument("--lin", help="LPIPS lin weights (weights/v0.1/<net>.pth)")
    args = parser.parse_args()

    try:
        import torch
    except ImportError:
        sys.exit("convert_lpips_weights.py needs PyTorch (pip install torch torchvision lpips)")

    if args.from_torchvision:
        if not args.lin:
            sys.exit("--from-torchvision needs --lin weights/v0.1/%s.pth" % args.net)
        weights = from_torchvision(args.net, args.lin)
    else:
        weights = from_lpips_package(args.net)

    expected = {f"features.{i}.{p}" for i in CONVS[args.net] for p in ("weight", "bias")}
    expected |= {f"lin.{k}.weight" for k in range(5)}
    missing = sorted(expected - set(weights))
    if missing:
        sys.exit("missing tensors: " + ", ".join(missing))
    out = {k: weights[k].detach().to(torch.float32).contiguous().clone() for k in sorted(expected)}
    out.update({"kind": "wmfc-lpips-weights", "format_version": 1, "net": args.net})
    torch.save(out, args.out)  # zip format, read by LibTorch's torch::pickle_load
    print(f"wrote {args.out}: {len(expected)} tensors for LPIPS-{args.net}")


if __name__ == "__main__":
    main()
