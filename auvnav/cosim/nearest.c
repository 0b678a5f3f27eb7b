/* Exact nearest-point distances for the smoothed track distance (auvnav/cosim/nearest.py).
 *
 * The track's points are bucketed in a uniform grid of square cells (cell_start: the first point
 * of each cell in px/py, cells row by row, nx * ny + 1 entries). For each query point the cells
 * are searched ring by ring around the query's cell (clamped into the grid) until the next ring
 * cannot hold a nearer point: every cell of ring r lies at least (r - 1) * s from the query along
 * x or y. The squared distance is dx * dx + dy * dy, as scipy's cKDTree computes it (compiled
 * with -ffp-contract=off: no fused multiply-add), so the minimum is the k-d tree's bit for bit.
 * A query farther than `reach` from the grid gets -1 (the caller asks the k-d tree). */
#include <math.h>
#include <stdint.h>

void an_nearest_d2(const double *px, const double *py, const int64_t *cell_start, int64_t nx, int64_t ny,
                   double x0, double y0, double s, double reach,
                   const double *qx, const double *qy, int64_t nq, double *out)
{
    for (int64_t i = 0; i < nq; ++i) {
        double x = qx[i], y = qy[i];
        double fx = (x - x0) / s, fy = (y - y0) / s;
        if (!(fx > -reach && fy > -reach && fx < nx + reach && fy < ny + reach)) {
            out[i] = -1.0;
            continue;
        }
        int64_t cx = (int64_t)floor(fx), cy = (int64_t)floor(fy);
        if (cx < 0) cx = 0;
        if (cy < 0) cy = 0;
        if (cx >= nx) cx = nx - 1;
        if (cy >= ny) cy = ny - 1;
        double best = INFINITY;
        int64_t rmax = (nx > ny ? nx : ny);
        for (int64_t r = 0; r <= rmax; ++r) {
            if (r >= 2) {
                double lb = (double)(r - 1) * s * (1.0 - 1e-9);
                if (lb * lb > best) break;
            }
            int64_t ylo = cy - r, yhi = cy + r;
            for (int64_t j = ylo; j <= yhi; ++j) {
                if (j < 0 || j >= ny) continue;
                int edge = (j == ylo || j == yhi);
                int64_t step = edge ? 1 : 2 * r;
                for (int64_t k = cx - r; k <= cx + r; k += (step > 0 ? step : 1)) {
                    if (k < 0 || k >= nx) continue;
                    int64_t c = j * nx + k;
                    for (int64_t p = cell_start[c]; p < cell_start[c + 1]; ++p) {
                        double dx = x - px[p], dy = y - py[p];
                        double d = dx * dx + dy * dy;
                        if (d < best) best = d;
                    }
                }
            }
        }
        out[i] = best;
    }
}
