"""The worked example of docs/python.md: the shipped ISO test against the shipped parameters.

    PYTHONPATH=build/release/python python3 python/examples/iso_model_vs_dem.py data docs/python-iso.png
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import demcal  # noqa: E402

data, png = sys.argv[1], sys.argv[2]
run = demcal.read_run(data + "/paper.h5")
params = demcal.load_parameters(data + "/paper-parameters.toml")

iso = run.test("iso")
nu, p_star, stage = iso.series["nu"], iso.series["p_star"], iso.series["stage"]
print(f"{iso.name}: {len(nu)} samples, p_star in units '{iso.units['p_star']}'")

# The DEM's path: compression from its first state to its densest, then decompression to its end.
top = nu.max()
model = demcal.predict(params, [f"iso:nu={top!r}", f"iso:nu={nu[-1]!r}"], nu0=float(nu[0]),
                       max_increment=1e-4)

fig, ax = plt.subplots(figsize=(5.5, 4), dpi=90)
for branch, label in ((0, "compression"), (1, "decompression")):
    dem = stage == branch
    ax.plot(nu[dem], p_star[dem], "o", ms=3, label=f"DEM, {label}")
    m = model["segment"] == branch
    ax.plot(model["nu"][m], model["p_star"][m], "-", label=f"model, {label}")
ax.set_xlabel("volume fraction ν")
ax.set_ylabel("p*")
ax.set_yscale("log")
ax.set_ylim(1e-4, 0.3)
ax.legend(fontsize=8, loc="lower right")
ax.set_title("ISO test of data/paper.h5, data/paper-parameters.toml")
fig.tight_layout()
fig.savefig(png)
print("wrote", png)
