"""Where the two runs fall: the falls of their 13 push-0.5 evals (eval/NAME-p0.5-seedS.json),
counted by the episode's command, the time of the fall and the episode's conditions.
Usage, from this folder: python falls_by_command.py > eval/falls_by_command.txt
(or python falls_by_command.py EVAL_DIR NAME...: other runs' evals, as session 31's)"""
import json
import sys

folder, names = (sys.argv[1], sys.argv[2:]) if len(sys.argv) > 2 else ("eval", ["go2-linvel", "b2-linvel"])
for name in names:
    falls = []
    for seed in range(13):
        listed = json.load(open(f"{folder}/{name}-p0.5-seed{seed}.json"))["falls"]
        falls += listed if isinstance(listed, list) else []  # 0 when none fell

    def count(condition):
        return sum(1 for fall in falls if condition(fall["command"], fall))

    print(f"{name}: {len(falls)} falls over seeds 0-12 (pushes <= 0.5 m/s):",
          f"backwards (vx < -0.1) {count(lambda c, f: c[0] < -0.1)},",
          f"|vy| >= 0.3 {count(lambda c, f: abs(c[1]) >= 0.3)},",
          f"both {count(lambda c, f: c[0] < -0.1 and abs(c[1]) >= 0.3)},",
          f"|vx| >= 0.6 {count(lambda c, f: abs(c[0]) >= 0.6)},",
          f"|wz| >= 0.5 {count(lambda c, f: abs(c[2]) >= 0.5)},",
          f"within 2 s after the push at 5 s {count(lambda c, f: 5.0 <= f['at_s'] <= 7.0)},",
          f"payload >= 1.67 kg {count(lambda c, f: f['added_base_mass_kg'] >= 1.67)},",
          f"friction scale < 0.75 {count(lambda c, f: f['friction_scale'] < 0.75)}")
