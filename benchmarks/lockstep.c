/* A perfectly parallel lock-step job: the machine's ceiling for geosph's
 * OpenMP and MPI speed-ups.
 *
 * Each "step" is a sequence of OpenMP loops over N items (static schedule,
 * as geosph's loops), each ended by the loop's barrier, like the groups
 * and loops of one geosph step, and each touching memory the way an SPH
 * loop does:
 *
 *   pW  a neighbour loop: item i sits on a square lattice NY items high
 *       (column by column, as geosph's lattices), its neighbours are the
 *       items within 3.16 spacings (29 of them inside, like geosph's
 *       lists with the skin); for each of 4 outputs it gathers one of 4
 *       input arrays from every neighbour and runs a chain of W
 *       multiply-adds per neighbour;
 *   eW  a per-item loop: 4 arrays, each updated in place by a chain of W
 *       multiply-adds (the integrator and the post_loops).
 *
 * Loops alternate between two sets of 4 arrays (one is read while the
 * other is written), so the values flow from loop to loop as properties
 * do.  There is no serial part, no imbalance, no allocation, no Python.
 * Run with OMP_NUM_THREADS=1 and 2, the ratio of the rates is what a code
 * with no overhead reaches on this machine when its threads meet many
 * times per step -- the VM's stalls and the contention for its caches and
 * memory included.
 *
 *   lockstep N NY STEPS WARMUP LOOPS    (LOOPS: e.g. p3,e10,p3,e10)
 *
 * prints one JSON object: the timed seconds, the CPU seconds of the
 * process, the CPU time the hypervisor took from the VM during the timed
 * steps (steal, /proc/stat), the distribution of the steps' wall times
 * and a checksum of all arrays.  Built and run by benchmarks/lockstep.py.
 */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#define RADIUS2 9    /* neighbours within 3 spacings */
#define MAXLOOPS 64

static double cpu_seconds(void)
{
    struct rusage r;
    getrusage(RUSAGE_SELF, &r);
    return r.ru_utime.tv_sec + 1e-6 * r.ru_utime.tv_usec +
           r.ru_stime.tv_sec + 1e-6 * r.ru_stime.tv_usec;
}

/* steal ticks of all CPUs since boot (the 8th value of the "cpu" line) */
static double steal_seconds(void)
{
    FILE *f = fopen("/proc/stat", "r");
    double v[8] = {0};
    if (!f)
        return -1.0;
    if (fscanf(f, "cpu %lf %lf %lf %lf %lf %lf %lf %lf", &v[0], &v[1],
               &v[2], &v[3], &v[4], &v[5], &v[6], &v[7]) != 8)
        v[7] = -1.0;
    fclose(f);
    return v[7] < 0 ? -1.0 : v[7] / sysconf(_SC_CLK_TCK);
}

/* peak resident memory of this program in kB (VmHWM: of this image alone;
 * getrusage's ru_maxrss keeps the peak of the process before its exec) */
static long peak_rss_kb(void)
{
    FILE *f = fopen("/proc/self/status", "r");
    char line[256];
    long kb = -1;
    if (!f)
        return -1;
    while (fgets(line, sizeof line, f))
        if (sscanf(line, "VmHWM: %ld", &kb) == 1)
            break;
    fclose(f);
    return kb;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* neighbour lists (CSR) of the lattice: start[i]..start[i+1] in nbr */
static void build_lists(long n, long ny, long **start_out, long **nbr_out)
{
    long nx = (n + ny - 1) / ny, cap = 0, k = 0;
    for (int dc = -3; dc <= 3; dc++)
        for (int dr = -3; dr <= 3; dr++)
            cap += dc * dc + dr * dr <= RADIUS2;
    long *start = malloc((n + 1) * sizeof(long));
    long *nbr = malloc(n * cap * sizeof(long));
    for (long i = 0; i < n; i++) {
        long c = i / ny, r = i % ny;
        start[i] = k;
        for (int dc = -3; dc <= 3; dc++)
            for (int dr = -3; dr <= 3; dr++) {
                long cc = c + dc, rr = r + dr, j = cc * ny + rr;
                if (dc * dc + dr * dr <= RADIUS2 && cc >= 0 && cc < nx &&
                    rr >= 0 && rr < ny && j < n)
                    nbr[k++] = j;
            }
    }
    start[n] = k;
    *start_out = start;
    *nbr_out = nbr;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: %s N NY STEPS WARMUP LOOPS\n", argv[0]);
        return 2;
    }
    long n = atol(argv[1]), ny = atol(argv[2]);
    int steps = atoi(argv[3]), warmup = atoi(argv[4]);
    char kind[MAXLOOPS];
    int work[MAXLOOPS], nloops = 0, bad = 0;
    for (char *t = strtok(argv[5], ","); t; t = strtok(NULL, ",")) {
        if (nloops == MAXLOOPS || (t[0] != 'p' && t[0] != 'e') ||
            atoi(t + 1) < 1) {
            bad = 1;
            break;
        }
        kind[nloops] = t[0];
        work[nloops++] = atoi(t + 1);
    }
    if (n < 1 || ny < 1 || steps < 1 || warmup < 0 || nloops < 1 || bad) {
        fprintf(stderr, "lockstep: bad arguments\n");
        return 2;
    }
    long *start, *nbr;
    build_lists(n, ny, &start, &nbr);
    double *a[2][4];
    for (int s = 0; s < 2; s++)
        for (int m = 0; m < 4; m++) {
            a[s][m] = malloc(n * sizeof(double));
            for (long i = 0; i < n; i++)
                a[s][m][i] = 1.0 + 1e-3 * m + 1e-9 * i;
        }
    double *dt = malloc(steps * sizeof(double));

    double t0 = 0, c0 = 0, s0 = 0;
    int set = 0;
    for (int s = -warmup; s < steps; s++) {
        if (s == 0) {
            t0 = omp_get_wtime();
            c0 = cpu_seconds();
            s0 = steal_seconds();
        }
        double ts = omp_get_wtime();
        for (int k = 0; k < nloops; k++) {
            int w = work[k];
            if (kind[k] == 'p') {
                double **in = a[set], **out = a[1 - set];
#pragma omp parallel for schedule(static)
                for (long i = 0; i < n; i++) {
                    long j0 = start[i], j1 = start[i + 1];
                    for (int m = 0; m < 4; m++) {
                        const double *src = in[m];
                        double own = src[i], acc = 0.0;
                        for (long q = j0; q < j1; q++) {
                            double v = src[nbr[q]] - 0.5 * own;
                            for (int j = 0; j < w; j++)
                                v = v * 0.999 + 1e-3;
                            acc += v;
                        }
                        out[m][i] = acc / (double)(j1 - j0) + 0.5 * own;
                    }
                }
                set = 1 - set;
            } else {
                double **x = a[set];
#pragma omp parallel for schedule(static)
                for (long i = 0; i < n; i++)
                    for (int m = 0; m < 4; m++) {
                        double v = x[m][i];
                        for (int j = 0; j < w; j++)
                            v = v * 0.999999 + 1e-6;
                        x[m][i] = v;
                    }
            }
        }
        if (s >= 0)
            dt[s] = omp_get_wtime() - ts;
    }
    double timed = omp_get_wtime() - t0;
    double cpu = cpu_seconds() - c0;
    double s1 = steal_seconds();
    double steal = (s0 < 0 || s1 < 0) ? -1.0 : s1 - s0;

    double total = 0, slow = 0, check = 0;
    for (int s = 0; s < steps; s++)
        total += dt[s];
    for (int s = 0; s < 2; s++)
        for (int m = 0; m < 4; m++)
            for (long i = 0; i < n; i++)
                check += a[s][m][i];
    qsort(dt, steps, sizeof(double), cmp);
    double p50 = dt[steps / 2];
    int nslow = 0;
    for (int s = 0; s < steps; s++)
        if (dt[s] > 3 * p50) {
            nslow++;
            slow += dt[s];
        }
    printf("{\"n\": %ld, \"ny\": %ld, \"pairs\": %ld, \"steps\": %d, "
           "\"loops_per_step\": %d, \"threads\": %d, \"timed_s\": %.9g, "
           "\"cpu_timed_s\": %.9g, \"steal_timed_s\": %.9g, "
           "\"step_ms\": {\"p50\": %.9g, \"p90\": %.9g, \"p99\": %.9g, "
           "\"max\": %.9g}, \"slow_steps\": %d, "
           "\"slow_steps_share_of_time\": %.9g, \"peak_rss_kb\": %ld, "
           "\"checksum\": %.17g}\n",
           n, ny, start[n], steps, nloops, omp_get_max_threads(), timed,
           cpu, steal, 1e3 * p50, 1e3 * dt[(int)(0.9 * (steps - 1))],
           1e3 * dt[(int)(0.99 * (steps - 1))], 1e3 * dt[steps - 1], nslow,
           total > 0 ? slow / total : 0.0, peak_rss_kb(), check);
    return 0;
}
