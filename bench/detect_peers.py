#!/usr/bin/python3
"""Times photutils DAOStarFinder (+ astropy Gaussian fits) and SEP on one FITS frame.

Run by bench/detect_bench.cpp with /usr/bin/python3 (Debian python3-photutils, python3-sep):
    detect_peers.py FRAME.fits FWHM_PX THRESHOLD_SIGMA REPEATS N_FIT
Prints one JSON line: median milliseconds per frame for each peer and the detection counts.
"""
import json
import sys
import time

import numpy as np
from astropy.io import fits
from astropy.stats import sigma_clipped_stats


def median_ms(fn, repeats):
    """Median wall and process-CPU milliseconds of fn() over repeats calls, and its last result."""
    times, cpu, out = [], [], None
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        cpu.append((time.process_time() - c0) * 1e3)
        times.append((time.perf_counter() - t0) * 1e3)
    return float(np.median(times)), float(np.median(cpu)), out


def main():
    path, fwhm, thresh, repeats, n_fit = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    data = fits.getdata(path).astype(np.float32)
    result = {}
    try:
        from photutils.detection import DAOStarFinder

        def photutils_run():
            _, median, std = sigma_clipped_stats(data, sigma=3.0)
            finder = DAOStarFinder(fwhm=fwhm, threshold=thresh * std, sigma_radius=2.0)
            return finder(data - median)

        ms, cpu, tab = median_ms(photutils_run, repeats)
        result["photutils_ms"] = ms
        result["photutils_cpu_ms"] = cpu
        result["photutils_n"] = 0 if tab is None else len(tab)
        if tab is not None and n_fit > 0:
            from astropy.modeling import fitting, models
            tab.sort("flux", reverse=True)
            half = int(np.ceil(2 * fwhm)) + 1
            _, median, _ = sigma_clipped_stats(data, sigma=3.0)

            def fit_run():
                fitter = fitting.LevMarLSQFitter()
                done = 0
                for row in tab:
                    x, y = int(round(row["xcentroid"])), int(round(row["ycentroid"]))
                    if x < half or y < half or x + half >= data.shape[1] or y + half >= data.shape[0]:
                        continue
                    cut = data[y - half:y + half + 1, x - half:x + half + 1] - median
                    yy, xx = np.mgrid[:cut.shape[0], :cut.shape[1]]
                    g = models.Gaussian2D(cut.max(), half, half, fwhm / 2.3548, fwhm / 2.3548)
                    fitter(g, xx, yy, cut)
                    done += 1
                    if done >= n_fit:
                        break
                return done

            ms_fit, cpu_fit, done = median_ms(fit_run, max(1, repeats // 2))
            result["photutils_fit_ms"] = ms_fit
            result["photutils_fit_cpu_ms"] = cpu_fit
            result["photutils_fit_n"] = done
    except ImportError as exc:
        result["photutils_error"] = str(exc)
    try:
        import sep

        def sep_run():
            d = np.ascontiguousarray(data, dtype=np.float32)
            bkg = sep.Background(d)
            return sep.extract(d - bkg, thresh, err=bkg.globalrms)

        ms, cpu, objs = median_ms(sep_run, repeats)
        result["sep_ms"] = ms
        result["sep_cpu_ms"] = cpu
        result["sep_n"] = len(objs)
    except ImportError as exc:
        result["sep_error"] = str(exc)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
