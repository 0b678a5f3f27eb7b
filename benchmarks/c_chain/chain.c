/* The pool chain as one plain C function (benchmarks/c_chain): vehicle -> sonar -> navigator ->
 * smoother, in the order of the master's Gauss-Seidel loop, each block's outputs handed to the
 * next as plain doubles (systems/pool/SystemStructure.ssd: vehicle x, y, theta -> sonar; sonar
 * range, bearing and vehicle speed_measured, heading_measured -> navigator; navigator x, y ->
 * smoother x_in, y_in). The blocks are the twins' own code (block.c).
 *
 * Three variants, each recording per step (vehicle x, y, navigator x, y, smoother x, y):
 *   floor_chain           direct calls (one LTO build: the compiler may inline the blocks);
 *   floor_chain_indirect  the same, each block called through a function pointer read from a
 *                         volatile table every step (one indirect, not inlinable call per block);
 *   floor_chain_scanned   floor_chain with each block's input scans (instance.c) before its step;
 *   floor_chain_instance  each block through its instance's doStep (an_do_step: the input scans,
 *                         the step rule), inputs and outputs in the instance's value array: the
 *                         FMU without its FMI glue (no fmi2SetReal/GetReal, no value references).
 * Each does steps k0 .. k0 + n - 1 (t = t0 + (k0 + k) h, as steploop.c) and returns the number
 * of steps done (< n when a block failed).
 */
#include <stddef.h>

#define FLOOR_API __attribute__((visibility("default")))

typedef struct an_instance an_instance;

int floor_vehicle_step(an_instance *inst, double t, double *out);
int floor_sonar_step(an_instance *inst, double t, double x, double y, double theta, double *out);
int floor_navigator_step(an_instance *inst, double t, double range, double bearing, double speed, double heading,
                         double *out);
int floor_smoother_step(an_instance *inst, double t, double x_in, double y_in, double *out);
int floor_vehicle_scan(an_instance *inst);
int floor_sonar_scan(an_instance *inst);
int floor_navigator_scan(an_instance *inst);
int floor_smoother_scan(an_instance *inst);
int floor_vehicle_dostep(an_instance *inst, double t, double h);
int floor_sonar_dostep(an_instance *inst, double t, double h);
int floor_navigator_dostep(an_instance *inst, double t, double h);
int floor_smoother_dostep(an_instance *inst, double t, double h);

#define RECORD(row, vo, no, mo) \
    ((row)[0] = (vo)[0], (row)[1] = (vo)[1], (row)[2] = (no)[0], (row)[3] = (no)[1], (row)[4] = (mo)[0], \
     (row)[5] = (mo)[1])

FLOOR_API long floor_chain(an_instance *veh, an_instance *son, an_instance *nav, an_instance *smo, double t0,
                           double h, long k0, long n, double *rows)
{
    double vo[5], so[2], no[2], mo[2];
    long k;
    for (k = 0; k < n; k++) {
        double t = t0 + (double)(k0 + k) * h;
        if (floor_vehicle_step(veh, t, vo) || floor_sonar_step(son, t, vo[0], vo[1], vo[2], so) ||
            floor_navigator_step(nav, t, so[0], so[1], vo[3], vo[4], no) ||
            floor_smoother_step(smo, t, no[0], no[1], mo))
            return k;
        RECORD(rows + 6 * k, vo, no, mo);
    }
    return n;
}

/* floor_chain with each block's input scans (instance.c) before its step: what the scans cost */
FLOOR_API long floor_chain_scanned(an_instance *veh, an_instance *son, an_instance *nav, an_instance *smo,
                                   double t0, double h, long k0, long n, double *rows)
{
    double vo[5], so[2], no[2], mo[2];
    long k;
    for (k = 0; k < n; k++) {
        double t = t0 + (double)(k0 + k) * h;
        if (floor_vehicle_scan(veh) || floor_vehicle_step(veh, t, vo) || floor_sonar_scan(son) ||
            floor_sonar_step(son, t, vo[0], vo[1], vo[2], so) || floor_navigator_scan(nav) ||
            floor_navigator_step(nav, t, so[0], so[1], vo[3], vo[4], no) || floor_smoother_scan(smo) ||
            floor_smoother_step(smo, t, no[0], no[1], mo))
            return k;
        RECORD(rows + 6 * k, vo, no, mo);
    }
    return n;
}

typedef int (*veh_fn)(an_instance *, double, double *);
typedef int (*son_fn)(an_instance *, double, double, double, double, double *);
typedef int (*nav_fn)(an_instance *, double, double, double, double, double, double *);
typedef int (*smo_fn)(an_instance *, double, double, double, double *);
static veh_fn volatile veh_step = floor_vehicle_step;
static son_fn volatile son_step = floor_sonar_step;
static nav_fn volatile nav_step = floor_navigator_step;
static smo_fn volatile smo_step = floor_smoother_step;

FLOOR_API long floor_chain_indirect(an_instance *veh, an_instance *son, an_instance *nav, an_instance *smo,
                                    double t0, double h, long k0, long n, double *rows)
{
    double vo[5], so[2], no[2], mo[2];
    long k;
    for (k = 0; k < n; k++) {
        double t = t0 + (double)(k0 + k) * h;
        if (veh_step(veh, t, vo) || son_step(son, t, vo[0], vo[1], vo[2], so) ||
            nav_step(nav, t, so[0], so[1], vo[3], vo[4], no) || smo_step(smo, t, no[0], no[1], mo))
            return k;
        RECORD(rows + 6 * k, vo, no, mo);
    }
    return n;
}

/* r: the four instances' value arrays; ix: the indices, in this order: vehicle x, y, theta,
 * speed_measured, heading_measured; sonar x, y, theta, range, bearing; navigator range, bearing,
 * speed, heading, x, y; smoother x_in, y_in, x, y. With width > 0 each step also copies the row
 * the master records (every output of every block, then every input: value wc[j], wi[j]) into
 * wide (n x width), as steploop.c copies its rows. */
FLOOR_API long floor_chain_instance(an_instance *veh, an_instance *son, an_instance *nav, an_instance *smo,
                                    double *const *r, const int *ix, int width, const int *wc, const int *wi,
                                    double *wide, double t0, double h, long k0, long n, double *rows)
{
    int j;
    double *rv = r[0], *rs = r[1], *rn = r[2], *rm = r[3];
    long k;
    for (k = 0; k < n; k++) {
        double t = t0 + (double)(k0 + k) * h, *row = rows + 6 * k;
        if (floor_vehicle_dostep(veh, t, h) >= 2)
            return k;
        rs[ix[5]] = rv[ix[0]];
        rs[ix[6]] = rv[ix[1]];
        rs[ix[7]] = rv[ix[2]];
        if (floor_sonar_dostep(son, t, h) >= 2)
            return k;
        rn[ix[10]] = rs[ix[8]];
        rn[ix[11]] = rs[ix[9]];
        rn[ix[12]] = rv[ix[3]];
        rn[ix[13]] = rv[ix[4]];
        if (floor_navigator_dostep(nav, t, h) >= 2)
            return k;
        rm[ix[16]] = rn[ix[14]];
        rm[ix[17]] = rn[ix[15]];
        if (floor_smoother_dostep(smo, t, h) >= 2)
            return k;
        row[0] = rv[ix[0]];
        row[1] = rv[ix[1]];
        row[2] = rn[ix[14]];
        row[3] = rn[ix[15]];
        row[4] = rm[ix[18]];
        row[5] = rm[ix[19]];
        for (j = 0; j < width; j++)
            wide[(size_t)k * (size_t)width + (size_t)j] = r[wc[j]][wi[j]];
    }
    return n;
}
