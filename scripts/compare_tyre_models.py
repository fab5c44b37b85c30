"""Compare the two tyre couplings (follower with tandem-cam enveloping vs MuJoCo contact).

Prints the 12 objectives of both on the smooth bump course (the study's 60 mm trapezoid)
at 30 and 60 km/h, and on a long gentle obstacle (2 m half-sine, 30 mm) where enveloping
does not matter, so that calibration and enveloping effects can be told apart.
Run: python scripts/compare_tyre_models.py   (about 10 s)
"""

from ridesim.params import load_vehicle
from ridesim.sim.simulate import SimConfig, simulate
from ridesim.summary import build_summary
from roads import make_course
from roads.obstacles import obstacle


def objectives(vehicle, road, speed, tyre_model):
    # lift-off is part of what is compared here, so it does not fail these runs
    cfg = SimConfig(speed_kmh=speed, tyre_model=tyre_model, max_airborne_s=5.0)
    result = simulate(vehicle, road, cfg)
    summary = build_summary(result, vehicle, road, cfg)
    peak = max(result.signals["fl_tire_fz_n"].max(), result.signals["rl_tire_fz_n"].max())
    return summary["objectives"], result.placement["airborne_s"], peak, result.wall_time_s / result.steps


def main():
    vehicle = load_vehicle("baseline")
    cases = [
        ("study bump 60 mm (trapezoid 100/25 mm)", make_course("bump", iso_class="none"), (30, 60)),
        ("gentle half-sine 2 m x 30 mm", make_course("bump", iso_class="none",
                                                      bump=obstacle("half_sine", base_m=2.0, height_m=0.03)),
         (30, 60)),
    ]
    for title, road, speeds in cases:
        for speed in speeds:
            f, air_f, peak_f, us_f = objectives(vehicle, road, speed, "follower")
            c, air_c, peak_c, us_c = objectives(vehicle, road, speed, "contact")
            print(f"\n{title}, {speed} km/h   (us/step follower {1e6 * us_f:.1f}, contact {1e6 * us_c:.1f})")
            print(f"  peak tyre load  follower {peak_f:8.0f} N   contact {peak_c:8.0f} N")
            print(f"  longest lift-off rear  follower {air_f['rl']:.3f} s   contact {air_c['rl']:.3f} s")
            worst = 0.0
            for k in f:
                ratio = c[k] / f[k] if f[k] else float("nan")
                worst = max(worst, abs(ratio - 1))
                print(f"  {k:>3}: follower {f[k]:9.4g}   contact {c[k]:9.4g}   contact/follower {ratio:6.3f}")
            print(f"  largest difference {100 * worst:.0f} %  ({'within' if worst <= 0.15 else 'outside'} 15 %)")


if __name__ == "__main__":
    main()
