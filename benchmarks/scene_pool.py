"""Time drawing a navigation training pool (every scenario x N scenes, train split) in one
process and in worker processes: ``python benchmarks/scene_pool.py --num 128 --workers 1 2``."""

from __future__ import annotations

import argparse
import json
import sys
import time

from lovon_jax import text
from lovon_jax.envs import scenes
from lovon_jax.vocab import load_vocabulary


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robot", default="go2")
    parser.add_argument("--num", type=int, default=128, help="scenes per scenario")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    vocab = load_vocabulary()
    tokenizer = text.Tokenizer.from_vocabulary(vocab)
    for workers in args.workers:
        started = time.perf_counter()
        for i, scenario in enumerate(scenes.SCENARIOS):  # the fine-tune's seeds (scene_seed 0)
            scenes.generate_scenes(args.robot, "train", scenario, args.num, 1000 * i, vocab, tokenizer,
                                   workers=workers)  # fmt: skip
        seconds = time.perf_counter() - started
        print(json.dumps({"robot": args.robot, "scenes": len(scenes.SCENARIOS) * args.num,
                          "workers": workers, "seconds": round(seconds, 1)}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
