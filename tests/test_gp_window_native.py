"""The sliding-window GP's plain C core (lbsc_fmi/native/gp_window.c) without Python: a small
C driver, compiled here against lbsc_fmi/native alone (no Python headers, no libpython),
observes the same sequence as :class:`~lbsc_fmi.control.gp.CompiledWindowGP` driven from
Python the way ChannelLearners drives it (update_predict, then a refit on the first full
window or a surprise, then predict again), and the two print the same bits: the C extension
is a wrapper around this core, and nothing in the core depends on Python.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import pytest

from lbsc_fmi.control.gp import CompiledWindowGP
from lbsc_fmi.control.gp.codes import RefitFlag
from lbsc_fmi.errors import ConfigError

pytestmark = pytest.mark.numerics

NATIVE = Path(__file__).resolve().parent.parent / "lbsc_fmi" / "native"
CFLAGS = ["-O2", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror"]

D, WINDOW = 2, 12
S2, LENGTH_SCALES, NOISE = 1.0, (0.8, 1.5), 1e-2
BOUNDS = (1e-6, 1e6, 1e-3, 1e3, 1e-8, 1e3)
MAX_ITER, BAND = 10, 3.0
REJECTED_AT, OUTLIER_AT, STEPS = 5, 30, 40

DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "gp_window.h"

static double next(void) {
    double v;
    if (scanf("%lf", &v) != 1) {
        fprintf(stderr, "bad input\n");
        exit(2);
    }
    return v;
}

static void hyper(const lbsc_window *s) {
    printf("hyper %.17g", s->s2);
    for (int k = 0; k < s->d; k++) printf(" %.17g", s->ls[k]);
    printf(" %.17g\n", s->noise);
}

int main(void) {
    const int d = (int)next(), w = (int)next(), max_iter = (int)next(), steps = (int)next();
    const double band = next(), s2 = next(), noise = next();
    double ls[16], bounds[6], x[16];
    for (int k = 0; k < d; k++) ls[k] = next();
    for (int k = 0; k < 6; k++) bounds[k] = next();
    const lbsc_refit_limits limits = {max_iter, 15000, 20, 0.0}; /* SciPy's defaults */
    lbsc_window s;
    int r = lbsc_window_init(&s, d, w, 0, 2);
    if (r == 0) r = lbsc_window_set_hyperparameters(&s, s2, ls, noise);
    if (r) {
        fprintf(stderr, "%s\n", lbsc_window_strerror(r));
        return 1;
    }
    for (int i = 0; i < steps; i++) {
        for (int k = 0; k < d; k++) x[k] = next();
        const double y = next();
        double mu, sigma, latent;
        int flags = lbsc_window_observe(&s, x, y, band, 1, &mu, &sigma);
        if (flags < 0) {
            fprintf(stderr, "observe: %s\n", lbsc_window_strerror(flags));
            return 1;
        }
        printf("step %d %d %.17g %.17g\n", i, flags, mu, sigma);
        if (flags) {
            lbsc_refit_info info;
            r = lbsc_window_refit(&s, bounds, &limits, &info);
            if (r < 0 || lbsc_window_predict(&s, x, &mu, &latent)) {
                fprintf(stderr, "refit: %s\n", lbsc_window_strerror(r));
                return 1;
            }
            printf("refit %d %.17g %.17g %d %d %d\n", info.improved, info.lml_start,
                   info.lml_end, info.nit, info.nfev, info.status);
            hyper(&s);
            printf("after %.17g %.17g\n", mu, sqrt(latent * latent + s.noise));
        }
    }
    /* two errors: their codes' messages are the Python exceptions' */
    r = lbsc_window_set_hyperparameters(&s, -1.0, ls, noise);
    printf("error %d %d %s\n", r, lbsc_window_error_kind(r), lbsc_window_strerror(r));
    bounds[1] = 0.5 * bounds[0];
    r = lbsc_window_refit(&s, bounds, &limits, NULL);
    printf("error %d %d %s\n", r, lbsc_window_error_kind(r), lbsc_window_strerror(r));
    lbsc_window_free(&s);
    return 0;
}
"""


def observations() -> list[tuple[list[float], float]]:
    """A smooth target on a slow path, one non-finite target (rejected) before the window is
    full, and one outlier after the first refit (a surprise)."""
    out = []
    for i in range(STEPS):
        x = [0.1 * i, math.sin(0.3 * i)]
        y = math.sin(x[0]) + 0.5 * math.cos(x[1]) + 0.01 * math.sin(7.3 * i)
        if i == REJECTED_AT:
            y = math.nan
        if i == OUTLIER_AT:
            y += 3.0
        out.append((x, y))
    return out


def g(v: float) -> str:
    return "%.17g" % v  # noqa: UP031 -- the C driver's printf format, to the bit


def python_lines() -> list[str]:
    """What the driver prints, computed by CompiledWindowGP (ChannelLearners' _settle)."""
    gp = CompiledWindowGP(
        D,
        window=WINDOW,
        signal_variance=S2,
        length_scales=list(LENGTH_SCALES),
        noise_variance=NOISE,
        signal_variance_bounds=BOUNDS[0:2],
        length_scale_bounds=BOUNDS[2:4],
        noise_variance_bounds=BOUNDS[4:6],
        refit_max_iter=MAX_ITER,
        refit_min_points=2,
    )
    gp.reset()
    lines = []
    for i, (x, y) in enumerate(observations()):
        mu, latent = gp.update_predict(x, y)
        sigma = math.sqrt(latent * latent + gp.noise_variance_)
        flags = RefitFlag.FIRST_FULL if gp.n_seen_ == gp.window else 0
        if abs(y - mu) > BAND * sigma and gp.n_obs_ >= 3:
            flags |= RefitFlag.SURPRISE
        lines.append(f"step {i} {int(flags)} {g(mu)} {g(sigma)}")
        if flags:
            gp.refit()
            assert gp.last_refit_ is not None
            improved, start, end, nit, nfev, status = gp.last_refit_
            lines.append(f"refit {int(improved)} {g(start)} {g(end)} {nit} {nfev} {status}")
            values = [gp.signal_variance_, *gp.length_scales_.tolist(), gp.noise_variance_]
            lines.append("hyper " + " ".join(g(v) for v in values))
            mu, latent = gp.predict(x)
            lines.append(f"after {g(mu)} {g(math.sqrt(latent * latent + gp.noise_variance_))}")
    return lines


def python_errors() -> list[str]:
    """The driver's two errors as the Python API raises them (kind 1: ConfigError)."""
    w = CompiledWindowGP(D, window=WINDOW).reset().core_  # the C Window
    messages = []
    with pytest.raises(ConfigError) as bad_s2:
        w.set_hyperparameters(-1.0, list(LENGTH_SCALES), NOISE)
    messages.append(str(bad_s2.value))
    with pytest.raises(ConfigError) as bad_bounds:
        w.refit((BOUNDS[0], 0.5 * BOUNDS[0], *BOUNDS[2:]), MAX_ITER, 0.0, 15000, 20)
    messages.append(str(bad_bounds.value))
    return messages


@pytest.fixture(scope="module")
def driver(tmp_path_factory: pytest.TempPathFactory) -> Path:
    compiler = shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler (cc)")
    tmp = tmp_path_factory.mktemp("gp-window-native")
    (tmp / "driver.c").write_text(DRIVER, encoding="utf-8")
    objects = []
    for source, std in (
        (tmp / "driver.c", "c99"),
        (NATIVE / "gp_window.c", "c99"),
        (NATIVE / "gp_refit.c", "c99"),
        (NATIVE / "lbfgsb.c", "c99"),
        (NATIVE / "detmath.c", "c99"),
    ):
        obj = tmp / f"{source.stem}.o"
        subprocess.run(
            [
                compiler,
                f"-std={std}",
                *CFLAGS,
                "-I",
                str(NATIVE),
                "-I",
                str(NATIVE.parent / "control" / "gp"),
                "-c",
                str(source),
                "-o",
                str(obj),
            ],
            check=True,
        )
        objects.append(str(obj))
    exe = tmp / "driver"
    subprocess.run([compiler, *objects, "-o", str(exe), "-lm"], check=True)
    return exe


def test_the_core_includes_no_python() -> None:
    for name in ("gp_window.h", "gp_window.c"):
        text = (NATIVE / name).read_text(encoding="utf-8")
        assert "Python.h" not in text and "Py_" not in text, name


def test_the_plain_c_core_computes_the_compiled_gps_bits(driver: Path) -> None:
    header = [D, WINDOW, MAX_ITER, STEPS, BAND, S2, NOISE, *LENGTH_SCALES, *BOUNDS]
    tokens = [float(v).hex() for v in header]
    for x, y in observations():
        tokens += [v.hex() for v in (*x, y)]
    run = subprocess.run(
        [str(driver)], input=" ".join(tokens), capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    out = run.stdout.splitlines()
    steps = [line for line in out if not line.startswith("error ")]
    expected = python_lines()
    assert steps == expected

    # the sequence exercises what it claims: one rejected target, the first-full refit, and
    # (at the outlier) a surprise refit
    flags = [int(line.split()[2]) for line in steps if line.startswith("step ")]
    assert flags[OUTLIER_AT] & RefitFlag.SURPRISE
    assert [i for i, f in enumerate(flags) if f & RefitFlag.FIRST_FULL] == [WINDOW]
    assert sum(line.startswith("refit 1 ") for line in steps) >= 1

    errors = [line.split(" ", 3) for line in out if line.startswith("error ")]
    assert [(int(code) < 0, int(kind)) for _, code, kind, _ in errors] == [(True, 1), (True, 1)]
    assert [message for *_, message in errors] == python_errors()
