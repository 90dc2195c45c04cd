"""The protocol's five evals of each named policy, from this record's eval/ folder.
Usage: python loco_table.py eval go2-shipped go2-cont"""
import json
import sys

d = sys.argv[1]
for name in sys.argv[2:]:
    print(name)
    f = n = 0
    for v in ["p0.5-seed0", "p0.5-seed1", "p0.5-seed2", "p1.0", "nopush"]:
        r = json.load(open(f"{d}/{name}-{v}.json"))
        m, e = r["metrics"], r["episodes"]
        k = round(m["fall_rate"] * e)
        print("  %-11s lin %.3f yaw %.3f falls %.1f %% (%d/%d)"
              % (v, m["lin_vel_error_m_s"], m["yaw_rate_error_rad_s"], 100 * m["fall_rate"], k, e))
        if v.startswith("p0.5"):
            f += k
            n += e
    print("   pooled p0.5: %d/%d = %.1f %%" % (f, n, 100 * f / n))
