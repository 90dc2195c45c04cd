"""Pooled fall rate, with its Wilson 95 % interval, of a policy's push-0.5 evals over seeds.
Usage: python pooled_falls.py EVAL_DIR NAME FIRST_SEED LAST_SEED"""
import json
import math
import sys

d, name, first, last = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
falls = episodes = 0
for seed in range(first, last + 1):
    r = json.load(open(f"{d}/{name}-p0.5-seed{seed}.json"))
    k = round(r["metrics"]["fall_rate"] * r["episodes"])
    print(f"seed {seed}: {k}/{r['episodes']} falls, lin {r['metrics']['lin_vel_error_m_s']:.3f} m/s, "
          f"yaw {r['metrics']['yaw_rate_error_rad_s']:.3f} rad/s")
    falls += k
    episodes += r["episodes"]
p, z = falls / episodes, 1.96
centre = (p + z * z / (2 * episodes)) / (1 + z * z / episodes)
half = z * math.sqrt(p * (1 - p) / episodes + z * z / (4 * episodes**2)) / (1 + z * z / episodes)
print(f"pooled {falls}/{episodes} = {100 * p:.2f} %, Wilson 95 % [{100 * (centre - half):.2f}, {100 * (centre + half):.2f}] %")
