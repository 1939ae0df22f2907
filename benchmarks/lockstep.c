/* A perfectly parallel lock-step job: the machine's ceiling for geosph's
 * OpenMP and MPI speed-ups.
 *
 * Each "step" is a sequence of OpenMP loops over N items (static schedule,
 * as geosph's loops) separated by the loops' implicit barriers, like the
 * groups and loops of one geosph step.  The work is arithmetic on each
 * item's own value: no memory traffic, no load imbalance, no serial part.
 * Run with OMP_NUM_THREADS=1 and 2, the ratio of the rates is what a code
 * with no overhead at all reaches on this machine when its threads must
 * meet many times per step -- the VM's stalls included, which stop both
 * threads at the next barrier.
 *
 *   lockstep N STEPS WARMUP W1,W2,...   (Wk: multiply-adds per item in
 *                                        loop k of a step)
 *
 * prints one JSON object: the timed seconds, the CPU seconds of the
 * process, the CPU time the hypervisor took from the VM during the timed
 * steps (steal, /proc/stat), and the wall time of every step's
 * distribution.  Built and run by benchmarks/lockstep.py.
 */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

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

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    if (argc != 5) {
        fprintf(stderr, "usage: %s N STEPS WARMUP W1,W2,...\n", argv[0]);
        return 2;
    }
    long n = atol(argv[1]);
    int steps = atoi(argv[2]), warmup = atoi(argv[3]);
    int work[64], nloops = 0;
    for (char *t = strtok(argv[4], ","); t && nloops < 64;
         t = strtok(NULL, ","))
        work[nloops++] = atoi(t);
    if (n < 1 || steps < 1 || warmup < 0 || nloops < 1) {
        fprintf(stderr, "lockstep: bad arguments\n");
        return 2;
    }
    double *x = malloc(n * sizeof(double));
    double *dt = malloc(steps * sizeof(double));
    for (long i = 0; i < n; i++)
        x[i] = 1.0 + 1e-9 * i;

    double t0 = 0, c0 = 0, s0 = 0;
    for (int s = -warmup; s < steps; s++) {
        if (s == 0) {
            t0 = omp_get_wtime();
            c0 = cpu_seconds();
            s0 = steal_seconds();
        }
        double ts = omp_get_wtime();
        for (int k = 0; k < nloops; k++) {
            int w = work[k];
#pragma omp parallel for schedule(static)
            for (long i = 0; i < n; i++) {
                double v = x[i];
                for (int j = 0; j < w; j++)
                    v = v * 0.999999 + 1e-6;   /* a dependent chain */
                x[i] = v;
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
    for (long i = 0; i < n; i++)
        check += x[i];
    qsort(dt, steps, sizeof(double), cmp);
    double p50 = dt[steps / 2];
    int nslow = 0;
    for (int s = 0; s < steps; s++)
        if (dt[s] > 3 * p50) {
            nslow++;
            slow += dt[s];
        }
    printf("{\"n\": %ld, \"steps\": %d, \"loops_per_step\": %d, "
           "\"threads\": %d, \"timed_s\": %.9g, \"cpu_timed_s\": %.9g, "
           "\"steal_timed_s\": %.9g, \"step_ms\": {\"p50\": %.9g, "
           "\"p90\": %.9g, \"p99\": %.9g, \"max\": %.9g}, "
           "\"slow_steps\": %d, \"slow_steps_share_of_time\": %.9g, "
           "\"checksum\": %.17g}\n",
           n, steps, nloops, omp_get_max_threads(), timed, cpu, steal,
           1e3 * p50, 1e3 * dt[(int)(0.9 * (steps - 1))],
           1e3 * dt[(int)(0.99 * (steps - 1))], 1e3 * dt[steps - 1], nslow,
           total > 0 ? slow / total : 0.0, check);
    free(x);
    free(dt);
    return 0;
}
