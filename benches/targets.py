"""The speed targets of benches/bench.py, evaluated on one run's numbers (met or missed)."""

from __future__ import annotations

from typing import List


def check_targets(rows, gbs, ratio, ov, mem, kern, threads) -> List[dict]:
    """The speed targets, evaluated on this run's largest batch."""
    big = max(r["frames"] for r in rows)

    def row(impl, dtype):
        return next(r for r in rows if (r["impl"], r["frames"], r["dtype"]) == (impl, big, dtype))

    out = []

    def add(target, value, met):
        out.append({"target": target, "value": value, "met": bool(met)})

    for dt in ("float64", "float32"):
        o, f = row("dirinv out=", dt), row("dirinv fresh", dt)
        k = kern[dt]
        for name, g in (
            ("canonicalize_with_vectors", k["cwv_out_gb_per_s"]),
            ("to_invariant", k["to_invariant_out_gb_per_s"]),
        ):
            m = k["memcpy_gb_per_s"]  # in the same rounds as the kernel cases
            add(
                f"{dt} {name} out= >= 85% of {threads}-thread memcpy",
                f"{g:.1f} GB/s = {100 * g / m:.0f}% of {m:.1f} GB/s, memcpy measured in the "
                f"same rounds ({100 * g / gbs:.0f}% of 1-thread memcpy)",
                g >= 0.85 * m,
            )
        floor = k["cwv_out_s"] + k["fresh_floor_s"]
        add(
            f"{dt} fresh <= 1.1x (out= + page-fault floor)",
            f"{k['cwv_fresh_s'] * 1e3:.1f} ms vs {k['cwv_out_s'] * 1e3:.1f} + "
            f"{k['fresh_floor_s'] * 1e3:.1f} ms = {k['cwv_fresh_s'] / floor:.2f}x",
            k["cwv_fresh_s"] <= 1.1 * floor,
        )
        x = row("numpy", dt)["seconds"] / o["seconds"]
        add(f"{dt} out= >= 20x numpy", f"{x:.1f}x", x >= 20)
        x = row("numpy", dt)["seconds"] / f["seconds"]
        add(f"{dt} fresh >= 12x numpy", f"{x:.1f}x", x >= 12)
        peers = [p for p in ("scipy", "torch") if any(r["impl"] == p for r in rows)]
        for p in peers:
            x = row(p, dt)["seconds"] / f["seconds"]
            add(f"{dt} fresh >= 30x {p}", f"{x:.1f}x", x >= 30)
    for impl in ("dirinv out=", "dirinv fresh"):
        x = ratio[f"{impl} T={big}"]
        add(f"{impl}: float32 >= 1.8x float64 frames/s", f"{x:.2f}x", x >= 1.8)
    t1 = ov["T=1 to_invariant out= us"], ov["T=1 to_invariant fresh us"]
    add(
        "to_invariant at T = 1 <= 3 us (out= and fresh)",
        f"{t1[0]:.2f} us out=, {t1[1]:.2f} us fresh",
        max(t1) <= 3,
    )
    batch = {k[4:-3]: x for k, x in ov.items() if k.startswith("T=1 ") and "np.add" not in k}
    worst = max(batch, key=lambda k: batch[k])
    add_us = ov.get("T=1 np.add (T,3) us", 0.0)
    add(
        "every batch function at T = 1 <= 3 us (issue 24, item 5)",
        f"slowest: {worst} {batch[worst]:.2f} us (np.add {add_us:.2f} us)",
        batch[worst] <= 3,
    )
    extra = mem["extra_over_outputs_mb"]
    add(
        f"peak memory of a {mem['frames']:.0e}-frame float32 call <= outputs + small scratch",
        f"{extra:+.1f} MB over the outputs",
        extra <= 64,
    )
    return out
