"""Trains the segmentation network (net.py) on CamVid's train split and exports it to ONNX beside this file.

    nice -n 10 .venv/bin/python -m models.segmentation.train --checkpoints /work/seg_ckpt/main \
        --out models/segmentation/fast_scnn_camvid.onnx

One thread (torch.set_num_threads(1)), seeded (torch, and numpy per epoch), so that a run can be repeated (not yet
checked bit for bit: a second full run did not fit the sitting; exporting the same checkpoint twice does give the
same file). A checkpoint is written after every epoch and the run resumes from the last one, so it can span several
sittings (stop it with Ctrl-C or kill, start it again with the same arguments). Needs the `train` extra (torch,
onnx). Each epoch prints the training loss and the val mIoU; the shipped model is the last epoch's, whatever val
says (val is not used to choose anything).
`--renders N` mixes N simulator renders (poses drawn around the walks of every scenario outside Helsinki, seeded)
into training, `--renders-per-epoch` of them drawn afresh each epoch; Helsinki's renders are only scored, as a city
the network never saw. `--hold-out 0006R0` leaves a whole sequence out of training and scores it every epoch.
`--data` takes any folder laid out like CamVid's (train.txt, val.txt, 11 classes + void 11), which is how a user
retrains on their own images. `--device cuda` runs it on a GPU where one is present.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from models.segmentation.net import FastSCNN
from services.detection.camvid_crops import split_frames
from services.segmentation.labels import CLASS_NAMES, VOID, confusion, iou_per_class

HERE = Path(__file__).parent
INPUT_HW = (240, 320)
SCALE_RANGE = (0.75, 1.5)  # zoom on top of fitting the frame's width to the input
JITTER = 0.25  # brightness, contrast and saturation: x (1 +- JITTER); hue +- 8 degrees
CLASS_WEIGHT_C = 1.10  # ENet's class weight 1 / ln(c + p), with c softer than ENet's 1.02
SCORED_CITY = "helsinki"  # its scenarios' renders are scored, never trained on
SCORED_RENDERS_PER_SCENARIO = 20


def render_scenarios(scored: bool) -> list[str]:
    from services.sim import scenario as scenarios  # the simulator is needed only with renders

    return [n for n in scenarios.all_names() if n.startswith(SCORED_CITY) == scored]


def render_split(count: int, seed: int, scored: bool) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Simulator renders (RGB, labels) from poses around the scenarios' walks: `count` spread over the training
    scenarios, or SCORED_RENDERS_PER_SCENARIO from each of the scored city's."""
    from services.sim.label_frames import sample_varied

    names = render_scenarios(scored)
    images, labels = [], []
    for i, name in enumerate(names):
        n = SCORED_RENDERS_PER_SCENARIO if scored else count // len(names) + (i < count % len(names))
        for frame in sample_varied(name, n, np.random.default_rng([seed, i, scored])):
            images.append(np.ascontiguousarray(frame.bgr[..., ::-1]))
            labels.append(frame.labels)
    return images, labels


def cached_renders(path: Path, count: int, seed: int, scored: bool) -> tuple[list[np.ndarray], list[np.ndarray]]:
    if not path.exists():
        images, labels = render_split(count, seed, scored)
        np.savez_compressed(path, images=np.stack(images), labels=np.stack(labels))
    data = np.load(path)
    return list(data["images"]), list(data["labels"])


def load_split(pairs: list[tuple[Path, Path]]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    images, labels = [], []
    for image_path, label_path in pairs:
        image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
        label = cv2.imread(str(label_path), cv2.IMREAD_UNCHANGED)
        if image is None or label is None:
            sys.exit(f"cannot read {image_path} or {label_path}")
        images.append(cv2.cvtColor(image, cv2.COLOR_BGR2RGB))
        labels.append(label)
    return images, labels


def fit_input(image: np.ndarray, label: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray | None]:
    h, w = INPUT_HW
    small = cv2.resize(image, (w, h), interpolation=cv2.INTER_AREA)
    return small, None if label is None else cv2.resize(label, (w, h), interpolation=cv2.INTER_NEAREST)


def augment(image: np.ndarray, label: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random zoom, crop to the input size (void where the zoomed frame is smaller), flip and colour jitter."""
    h, w = INPUT_HW
    scale = w / image.shape[1] * rng.uniform(*SCALE_RANGE)
    size = (round(image.shape[1] * scale), round(image.shape[0] * scale))
    image = cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
    label = cv2.resize(label, size, interpolation=cv2.INTER_NEAREST)
    pad_y, pad_x = max(0, h - size[1]), max(0, w - size[0])
    if pad_y or pad_x:
        image = cv2.copyMakeBorder(image, 0, pad_y, 0, pad_x, cv2.BORDER_CONSTANT, value=(0, 0, 0))
        label = cv2.copyMakeBorder(label, 0, pad_y, 0, pad_x, cv2.BORDER_CONSTANT, value=VOID)
    y0 = int(rng.integers(0, label.shape[0] - h + 1))
    x0 = int(rng.integers(0, label.shape[1] - w + 1))
    image, label = image[y0 : y0 + h, x0 : x0 + w], label[y0 : y0 + h, x0 : x0 + w]
    if rng.random() < 0.5:
        image, label = image[:, ::-1], label[:, ::-1]
    hsv = cv2.cvtColor(np.ascontiguousarray(image), cv2.COLOR_RGB2HSV).astype(np.float32)
    hsv[..., 0] = (hsv[..., 0] + rng.uniform(-4, 4)) % 180  # OpenCV hue is degrees / 2
    hsv[..., 1] *= rng.uniform(1 - JITTER, 1 + JITTER)
    hsv[..., 2] *= rng.uniform(1 - JITTER, 1 + JITTER)
    out = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2RGB).astype(np.float32)
    mean = out.mean()
    out = (out - mean) * rng.uniform(1 - JITTER, 1 + JITTER) + mean
    return np.clip(out, 0, 255).astype(np.uint8), np.ascontiguousarray(label)


def to_tensor(images: list[np.ndarray]) -> torch.Tensor:
    return torch.from_numpy(np.stack(images)).permute(0, 3, 1, 2).float().div_(255.0)


def class_weights(labels: list[np.ndarray]) -> torch.Tensor:
    counts = np.zeros(len(CLASS_NAMES))
    for label in labels:
        counts += np.bincount(label.ravel(), minlength=VOID + 1)[: len(CLASS_NAMES)]
    weights = 1.0 / np.log(CLASS_WEIGHT_C + counts / counts.sum())
    return torch.tensor(weights / weights.mean(), dtype=torch.float32)


@torch.no_grad()
def evaluate(model: FastSCNN, images: list[np.ndarray], labels: list[np.ndarray], device: str) -> np.ndarray:
    """Confusion matrix (truth x prediction) at the input size, labels scaled with nearest neighbour."""
    model.eval()
    matrix = np.zeros((len(CLASS_NAMES), len(CLASS_NAMES)), dtype=np.int64)
    for image, label in zip(images, labels, strict=True):
        small, small_label = fit_input(image, label)
        assert small_label is not None
        prediction = model(to_tensor([small]).to(device)).argmax(1)[0].cpu().numpy()
        matrix += confusion(small_label, prediction)
    return matrix


def learning_rate(args: argparse.Namespace, step: int, steps_per_epoch: int) -> float:
    """Linear warm-up for one epoch, then cosine to zero at the last epoch."""
    warmup = steps_per_epoch
    total = args.epochs * steps_per_epoch
    if step < warmup:
        return args.lr * (step + 1) / warmup
    return args.lr * 0.5 * (1 + math.cos(math.pi * (step - warmup) / max(1, total - warmup)))


def export_onnx(model: FastSCNN, path: Path) -> str:
    """ONNX graph: input `rgb` 1x3x240x320 float RGB in [0, 1], output `logits` 1x11x120x160 (1/2 of the input)."""
    model = model.cpu().eval()
    model.full_size = False
    torch.onnx.export(
        model,
        (torch.zeros(1, 3, *INPUT_HW),),
        str(path),
        input_names=["rgb"],
        output_names=["logits"],
        opset_version=17,
        dynamo=False,
    )
    model.full_size = True
    return hashlib.sha256(path.read_bytes()).hexdigest()


def scores(matrix: np.ndarray) -> dict[str, object]:
    iou = iou_per_class(matrix)
    return {
        "miou": float(np.nanmean(iou)),
        "iou": {n: round(float(v), 4) for n, v in zip(CLASS_NAMES, iou, strict=True)},
    }


def training_args(args: argparse.Namespace) -> dict[str, str]:
    """What a resumed run must share with the run it resumes (not where it writes or runs)."""
    return {k: str(v) for k, v in vars(args).items() if k not in ("out", "device", "export_now", "threads")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data/camvid"))
    parser.add_argument("--checkpoints", type=Path, required=True, help="folder for checkpoints (outside git)")
    parser.add_argument("--epochs", type=int, default=60)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--lr", type=float, default=3e-3)
    parser.add_argument("--seed", type=int, default=18)
    parser.add_argument("--renders", type=int, default=0, help="simulator renders mixed into training")
    parser.add_argument("--renders-per-epoch", type=int, default=64)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--hold-out", default="", help="a sequence prefix (e.g. 0006R0) left out and scored")
    parser.add_argument("--out", type=Path, default=None, help="ONNX file written when the last epoch is done")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--export-now", action="store_true", help="export the last checkpoint to --out and stop")
    args = parser.parse_args()

    torch.set_num_threads(args.threads)
    cv2.setNumThreads(1)
    torch.manual_seed(args.seed)
    train_pairs = split_frames(args.data, "train")
    held_pairs = [p for p in train_pairs if args.hold_out and p[0].name.startswith(args.hold_out)]
    train_pairs = [p for p in train_pairs if p not in held_pairs]
    train_images, train_labels = load_split(train_pairs)
    val_images, val_labels = load_split(split_frames(args.data, "val"))
    held_images, held_labels = load_split(held_pairs)
    args.checkpoints.mkdir(parents=True, exist_ok=True)
    render_images, render_labels, scored_images, scored_labels = [], [], [], []
    if args.renders:
        render_images, render_labels = cached_renders(
            args.checkpoints / f"renders_{args.renders}_{args.seed}.npz", args.renders, args.seed, scored=False
        )
        scored_images, scored_labels = cached_renders(
            args.checkpoints / f"renders_scored_{args.seed}.npz", 0, args.seed, scored=True
        )
    print(
        f"{len(train_images)} train, {len(val_images)} val, {len(held_images)} held-out frames; "
        f"{len(render_images)} renders ({args.renders_per_epoch if render_images else 0} an epoch), "
        f"{len(scored_images)} scored renders",
        flush=True,
    )

    model = FastSCNN(len(CLASS_NAMES)).to(args.device)
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=1e-2)
    weights = class_weights(train_labels).to(args.device)
    last = args.checkpoints / "last.pt"
    epoch, history = 0, []
    if last.exists():
        state = torch.load(last, map_location=args.device, weights_only=False)
        if state["args"] != {k: str(v) for k, v in vars(args).items() if k not in ("out", "device", "export_now")}:
            sys.exit(f"{last} was written with other arguments: {state['args']}")
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        torch.set_rng_state(state["torch_rng"])
        epoch, history = state["epoch"], state["history"]
        print(f"resumed from {last} after epoch {epoch}", flush=True)
    print(f"{sum(p.numel() for p in model.parameters())} parameters, class weights {weights.cpu().numpy().round(2)}")
    if args.export_now:
        if args.out is None:
            sys.exit("--export-now needs --out")
        print(f"wrote {args.out} (epoch {epoch}) sha256 {export_onnx(model, args.out)}")
        return

    per_epoch = min(args.renders_per_epoch, len(render_images))
    steps_per_epoch = (len(train_images) + per_epoch) // args.batch
    t_sitting = time.perf_counter()
    earlier_minutes = float(history[-1]["minutes"]) if history else 0.0  # type: ignore[arg-type]  # other sittings
    while epoch < args.epochs:
        rng = np.random.default_rng([args.seed, epoch])
        pool = [(train_images[i], train_labels[i]) for i in range(len(train_images))]
        pool += [(render_images[i], render_labels[i]) for i in rng.choice(len(render_images), per_epoch, False)]
        order = rng.permutation(len(pool))
        model.train()
        losses = []
        for step in range(steps_per_epoch):
            batch = [augment(*pool[i], rng) for i in order[step * args.batch :][: args.batch]]
            x = to_tensor([b[0] for b in batch]).to(args.device)
            y = torch.from_numpy(np.stack([b[1] for b in batch])).long().to(args.device)
            for group in optimiser.param_groups:
                group["lr"] = learning_rate(args, epoch * steps_per_epoch + step, steps_per_epoch)
            loss = F.cross_entropy(model(x), y, weight=weights, ignore_index=VOID)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            losses.append(loss.item())
        epoch += 1
        record: dict[str, object] = {"epoch": epoch, "loss": float(np.mean(losses)), "minutes": 0.0}
        record["val"] = scores(evaluate(model, val_images, val_labels, args.device))
        if held_images:
            record["held_out"] = scores(evaluate(model, held_images, held_labels, args.device))
        if scored_images:
            record["renders_scored"] = scores(evaluate(model, scored_images, scored_labels, args.device))
        record["minutes"] = round(earlier_minutes + (time.perf_counter() - t_sitting) / 60, 1)
        history.append(record)
        held = f" held-out mIoU {record['held_out']['miou']:.3f}" if held_images else ""  # type: ignore[index]
        if scored_images:
            held += f" {SCORED_CITY} renders mIoU {record['renders_scored']['miou']:.3f}"  # type: ignore[index]
        val = record["val"]
        print(
            f"epoch {epoch}/{args.epochs} loss {record['loss']:.3f} val mIoU {val['miou']:.3f} road "  # type: ignore[index]
            f"{val['iou']['road']:.3f} pavement {val['iou']['pavement']:.3f}{held} ({record['minutes']} min)",  # type: ignore[index]
            flush=True,
        )
        state = {
            "model": model.state_dict(),
            "optimiser": optimiser.state_dict(),
            "torch_rng": torch.get_rng_state(),
            "epoch": epoch,
            "history": history,
            "args": training_args(args),
        }
        torch.save(state, args.checkpoints / "tmp.pt")
        (args.checkpoints / "tmp.pt").replace(last)
    print(json.dumps(history[-1], indent=1))
    if args.out is not None:
        sha = export_onnx(model, args.out)
        record = {
            "command": " ".join(["python -m models.segmentation.train", *sys.argv[1:]]),
            "seed": args.seed,
            "epochs": args.epochs,
            "hold_out": args.hold_out,
            "renders": args.renders,
            "renders_per_epoch": per_epoch,
            "render_scenarios": render_scenarios(False) if args.renders else [],
            "scored_render_scenarios": render_scenarios(True) if args.renders else [],
            "train_frames": len(train_images),
            "minutes": history[-1]["minutes"],
            "threads": args.threads,
            "onnx_sha256": sha,
            "last_epoch": history[-1],
            "val_miou_per_epoch": [round(float(h["val"]["miou"]), 4) for h in history],  # type: ignore[index]
        }
        args.out.with_suffix(".training.json").write_text(json.dumps(record, indent=1) + "\n")
        print(f"wrote {args.out} sha256 {sha}")


if __name__ == "__main__":
    main()
