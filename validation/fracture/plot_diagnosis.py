"""The 75 mm beam's diagnosis runs (diag_3pb_75_curves.csv: load against jack displacement of each variant)
as one figure, diag_3pb_75_curves.png. Run: .venv/bin/python validation/fracture/plot_diagnosis.py"""

from pathlib import Path

import pandas as pd

from cdem.postproc.figures import pyplot, save_figure

HERE = Path(__file__).resolve().parent
FT = 3.0e6  # Pa, the concrete's calibration target
MOR_PER_N = 3 * 0.2 / (2 * 0.075 * 0.075**2)  # Pa per N: 3 F L / (2 b d^2), span 200 mm, 75 x 75 mm


def main() -> None:
    df = pd.read_csv(HERE / "diag_3pb_75_curves.csv")
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.2, 4.6))
    for (_, variant), g in df.groupby(["run", "variant"], sort=False):
        peak = g["load_force_N"].max()
        ax.plot(
            g["jack_disp_m"] * 1e3,
            g["load_force_N"] / 1e3,
            lw=1.2,
            label=f"{variant}: MOR {peak * MOR_PER_N / FT:.2f} ft",
        )
    ax.axhline(
        1.81 * FT / MOR_PER_N / 1e3, color="0.3", ls=":", lw=1.2, label="fib Model Code 2010 eq. (5.1-8): 1.81 ft"
    )
    ax.set_xlabel("jack displacement (mm)")
    ax.set_ylabel("load (kN)")
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title(
        "75 x 75 mm beam, span 200 mm, brittle parallel bonds (ft 3.0 MPa): rate, supports, moment term", fontsize=9
    )
    save_figure(fig, HERE / "diag_3pb_75_curves.png")
    plt.close(fig)


if __name__ == "__main__":
    main()
