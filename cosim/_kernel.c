/* The master's stepping loop in C: the same FMI calls as cosim/execution.py's Python loop, in
 * the same order, on the same buffers (docs/master.md, "The compiled loop").
 *
 * cosim/kernel.py translates the prepared calls of a CoSimulation (cosim/fmu.py: fmi2DoStep,
 * batched fmi2Get* / fmi2Set*, the finite check of Real outputs, int <-> double conversions and
 * the slice copies of gathered inputs) into an array of ``cosim_op`` and calls
 * ``cosim_run_steps`` once per block of communication steps. Everything else (time base,
 * recording, signals, progress, error messages) stays in Python; this file only removes the
 * interpreter from the ~10 calls a step makes. Python's own loop stays the reference: a test
 * runs both on the same systems and compares every recorded number bit for bit.
 *
 * Built by pip as the optional extension module cosim._kernel (setup.py); loaded with
 * ctypes, so the module itself exports nothing to Python.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stddef.h>
#include <string.h>

typedef int (*cosim_do_step)(void *component, double t, double h, int no_set_prior_state);
typedef int (*cosim_transfer)(void *component, const unsigned int *vr, size_t n, void *values);

enum {
    COSIM_STEP = 0,      /* fmi2DoStep(component, t[k], h[k], fmi2True) */
    COSIM_CALL = 1,      /* fmi2Get* / fmi2Set*(component, vr, n, target) */
    COSIM_FINITE = 2,    /* every double target[0..n) finite, else a failure with status -1 */
    COSIM_TO_DOUBLE = 3, /* double target[i] = int source[i] */
    COSIM_TO_INT = 4,    /* int target[i] = (int) double source[i] (numpy's unsafe cast) */
    COSIM_COPY = 5       /* n doubles from source to target */
};

/* One operation; the layout is mirrored by cosim/kernel.py's ``Op``. */
typedef struct {
    int kind;
    void *function;
    void *component;
    const unsigned int *vr;
    size_t n;
    void *target;
    const void *source;
} cosim_op;

/* Run ``n_steps`` communication steps: step k calls every op, fmi2DoStep from t[k] with step
 * h[k], then (if ``rows`` is not NULL) copies the ``n_outputs`` doubles of ``outputs`` into row
 * k of ``rows``. Returns the number of steps completed; if that is less than ``n_steps``,
 * ``*failed_op`` is the index of the op that failed in the next step and ``*failed_status``
 * its fmi2Status (> fmi2Warning), or -1 for a non-finite value. Before each op, ``*position``
 * is set to k * n_ops + i: an FMU's log message that arrives during the call tells the master
 * (cosim.kernel.Program.time) at which communication point it came. */
long cosim_run_steps(const cosim_op *ops, long n_ops, const double *t, const double *h,
                     long n_steps, const double *outputs, long n_outputs, double *rows,
                     long *failed_op, int *failed_status, volatile long *position)
{
    for (long k = 0; k < n_steps; ++k) {
        for (long i = 0; i < n_ops; ++i) {
            const cosim_op *op = &ops[i];
            int status = 0;
            *position = k * n_ops + i;
            switch (op->kind) {
            case COSIM_STEP:
                status = ((cosim_do_step)op->function)(op->component, t[k], h[k], 1);
                break;
            case COSIM_CALL:
                status = ((cosim_transfer)op->function)(op->component, op->vr, op->n, op->target);
                break;
            case COSIM_FINITE: {
                const double *v = (const double *)op->target;
                for (size_t j = 0; j < op->n; ++j)
                    if (!isfinite(v[j]))
                        status = -1;
                break;
            }
            case COSIM_TO_DOUBLE: {
                const int *from = (const int *)op->source;
                double *to = (double *)op->target;
                for (size_t j = 0; j < op->n; ++j)
                    to[j] = (double)from[j];
                break;
            }
            case COSIM_TO_INT: {
                const double *from = (const double *)op->source;
                int *to = (int *)op->target;
                for (size_t j = 0; j < op->n; ++j)
                    to[j] = (int)from[j];
                break;
            }
            case COSIM_COPY:
                memcpy(op->target, op->source, op->n * sizeof(double));
                break;
            default:
                status = -2; /* cosim/kernel.py writes no other kind */
            }
            if (status > 1 || status < 0) {
                *failed_op = i;
                *failed_status = status;
                return k;
            }
        }
        if (rows != NULL)
            memcpy(rows + k * n_outputs, outputs, (size_t)n_outputs * sizeof(double));
    }
    return n_steps;
}

/* The size of ``cosim_op``, so that cosim/kernel.py can check its mirror of the layout. */
size_t cosim_op_size(void) { return sizeof(cosim_op); }

/* The version of cosim_run_steps' arguments, so that cosim/kernel.py refuses a stale build. */
int cosim_abi(void) { return 2; }

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "The master's compiled stepping loop (cosim/_kernel.c), called through ctypes by "
    "cosim.kernel.",
    -1, NULL, NULL, NULL, NULL, NULL};

PyMODINIT_FUNC PyInit__kernel(void) { return PyModule_Create(&kernel_module); }
