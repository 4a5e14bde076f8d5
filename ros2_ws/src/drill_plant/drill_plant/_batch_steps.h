/*
 * Compiled steps for batches stepped from Python (drill_controller.sensed_batch): the shared
 * covariance step of a batch's observer, its state pass over the runs, and one control instant of
 * B runs on a rig's sensing (sensors, the downhole tool's sample, the observer's pass, the laws). Included by _hybrid_core.c after its
 * argument helpers (Arg, take_buffer) and the law kernels (_control_laws.h).
 */
#ifndef DRILL_BATCH_STEPS_H
#define DRILL_BATCH_STEPS_H

/*
 * One step of a Kalman filter's covariance: prior = ad p ad' + qd (prior = p when predict is 0),
 * then the update observing the m (1 or 2) states idx with noise covariance r: gain = prior H'
 * (H prior H' + r)^-1 (S x m), posterior = (I - gain H) prior (I - gain H)' + gain r gain' (Joseph
 * form). Returns the last observed state's innovation variance. work holds S * S doubles.
 */
static double cov_update(Py_ssize_t S, int predict, const double *p, const double *ad, const double *qd,
                         const int *idx, Py_ssize_t m, const double *r, double *pr, double *post, double *g,
                         double *t)
{
    if (predict) {
        for (Py_ssize_t i = 0; i < S; i++)          /* t = ad p */
            for (Py_ssize_t j = 0; j < S; j++) {
                double acc = 0.0;
                for (Py_ssize_t l = 0; l < S; l++)
                    acc += ad[i * S + l] * p[l * S + j];
                t[i * S + j] = acc;
            }
        for (Py_ssize_t i = 0; i < S; i++)          /* prior = t ad' + qd */
            for (Py_ssize_t j = 0; j < S; j++) {
                double acc = 0.0;
                for (Py_ssize_t l = 0; l < S; l++)
                    acc += t[i * S + l] * ad[j * S + l];
                pr[i * S + j] = acc + qd[i * S + j];
            }
    } else if (pr != p) {
        memcpy(pr, p, S * S * sizeof(double));
    }
    /* s = H prior H' + r (m x m); gain' = s^-1 H prior, by elimination with partial pivoting */
    double sm[4];
    for (Py_ssize_t c = 0; c < m; c++)
        for (Py_ssize_t d = 0; d < m; d++)
            sm[c * m + d] = pr[idx[c] * S + idx[d]] + r[c * m + d];
    double innovation = sm[(m - 1) * m + (m - 1)];
    if (m == 1) {
        for (Py_ssize_t j = 0; j < S; j++)
            g[j] = pr[idx[0] * S + j] / sm[0];
    } else {
        int r0 = fabs(sm[0]) >= fabs(sm[2]) ? 0 : 1, r1 = 1 - r0;
        double a00 = sm[r0 * 2], a01 = sm[r0 * 2 + 1], a10 = sm[r1 * 2], a11 = sm[r1 * 2 + 1];
        double l = a10 / a00, u11 = a11 - l * a01;
        for (Py_ssize_t j = 0; j < S; j++) {
            double b0 = pr[idx[r0] * S + j], b1 = pr[idx[r1] * S + j];
            double x1 = (b1 - l * b0) / u11;
            g[j * 2 + 1] = x1;
            g[j * 2] = (b0 - a01 * x1) / a00;
        }
    }
    /* t = A prior with A = I - gain H; posterior = t A' + gain r gain' */
    for (Py_ssize_t i = 0; i < S; i++)
        for (Py_ssize_t j = 0; j < S; j++) {
            double acc = pr[i * S + j];
            for (Py_ssize_t c = 0; c < m; c++)
                acc -= g[i * m + c] * pr[idx[c] * S + j];
            t[i * S + j] = acc;
        }
    for (Py_ssize_t i = 0; i < S; i++)
        for (Py_ssize_t j = 0; j < S; j++) {
            double acc = t[i * S + j];
            for (Py_ssize_t c = 0; c < m; c++)
                acc -= t[i * S + idx[c]] * g[j * m + c];
            double grg = 0.0;
            for (Py_ssize_t c = 0; c < m; c++)
                for (Py_ssize_t d = 0; d < m; d++)
                    grg += g[i * m + c] * r[c * m + d] * g[j * m + d];
            post[i * S + j] = acc + grg;
        }
    return innovation;
}

static int index_of(PyObject *obj, Py_ssize_t S, int *idx, Py_ssize_t *m)
{
    Py_buffer ib;
    if (PyObject_GetBuffer(obj, &ib, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    *m = ib.len;
    int bad = ib.itemsize != 1 || ib.format == NULL || strcmp(ib.format, "b") != 0 || *m < 1 || *m > 2;
    for (Py_ssize_t c = 0; c < *m && !bad; c++) {
        idx[c] = ((const signed char *)ib.buf)[c];
        bad = idx[c] < 0 || idx[c] >= S;
    }
    PyBuffer_Release(&ib);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "covariance: index must be 1 or 2 int8 states of the filter");
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(covariance_step_doc,
"covariance_step(size, predict, p, ad, qd, index, r, prior, posterior, gain)\n"
"--\n\n"
"One step of a Kalman filter's covariance (drill_controller.observer_batch): prior = ad p ad' + qd\n"
"(prior = p when predict is 0), then the update observing the states index (1 or 2 of them, int8)\n"
"with noise covariance r: gain = prior H' (H prior H' + r)^-1 (size, m), posterior in Joseph form\n"
"(I - gain H) prior (I - gain H)' + gain r gain'. Returns the last observed state's innovation\n"
"variance (H prior H' + r).");

static PyObject *py_covariance_step(PyObject *mod, PyObject *args)
{
    int size, predict;
    PyObject *o[8];
    if (!PyArg_ParseTuple(args, "iiOOOOOOOO", &size, &predict, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6], &o[7]))
        return NULL;
    if (size < 1 || size > 4096) {
        PyErr_SetString(PyExc_ValueError, "covariance_step: size must be 1 to 4096");
        return NULL;
    }
    Py_ssize_t S = size, m;
    int idx[2] = {0, 0};
    if (index_of(o[3], S, idx, &m) < 0)
        return NULL;
    Arg a[7] = {
        {"p", o[0], "d", S * S, 0}, {"ad", o[1], "d", S * S, 0}, {"qd", o[2], "d", S * S, 0},
        {"r", o[4], "d", m * m, 0}, {"prior", o[5], "d", S * S, 1}, {"posterior", o[6], "d", S * S, 1},
        {"gain", o[7], "d", S * m, 1},
    };
    int ok = 1;
    for (int i = 0; i < 7 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    double *t = ok ? malloc(S * S * sizeof(double)) : NULL;
    if (ok && t == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    double innovation = NAN;
    if (ok)
        innovation = cov_update(S, predict, a[0].view.buf, a[1].view.buf, a[2].view.buf, idx, m, a[3].view.buf,
                                a[4].view.buf, a[5].view.buf, a[6].view.buf, t);
    free(t);
    for (int i = 0; i < 7; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    return PyFloat_FromDouble(innovation);
}

PyDoc_STRVAR(covariance_pass_doc,
"covariance_pass(size, steps, predict_first, p, ad, qd, surface_index, r_surface, frames, frame_index,\n"
"                r_frame, priors, gains, frame_gains, posterior)\n"
"--\n\n"
"The shared covariance over steps consecutive steps (drill_controller.observer_batch): at each, the\n"
"prior (p at the first step, predicted when predict_first; the step before's posterior predicted\n"
"after) into priors (steps, size, size), the surface update's gain into gains (steps, size, 2),\n"
"then frames[j] (float64 counts) frame updates with gains into frame_gains (F, size, 1), as\n"
"covariance_step does one by one. The posterior after the last goes to posterior; returns the\n"
"last step's table-speed innovation variance.");

static PyObject *py_covariance_pass(PyObject *mod, PyObject *args)
{
    int size, steps, predict_first, n_frames;
    PyObject *o[12];
    if (!PyArg_ParseTuple(args, "iiiiOOOOOOOOOOOO", &size, &steps, &predict_first, &n_frames, &o[0], &o[1], &o[2],
                          &o[3], &o[4], &o[5], &o[6], &o[7], &o[8], &o[9], &o[10], &o[11]))
        return NULL;
    if (size < 1 || size > 4096 || steps < 1 || n_frames < 0) {
        PyErr_SetString(PyExc_ValueError, "covariance_pass: size 1 to 4096, steps >= 1, frames >= 0");
        return NULL;
    }
    Py_ssize_t S = size, T = steps, F = n_frames, ms, mf;
    int is[2] = {0, 0}, ifr[2] = {0, 0};
    if (index_of(o[3], S, is, &ms) < 0 || index_of(o[6], S, ifr, &mf) < 0)
        return NULL;
    Arg a[10] = {
        {"p", o[0], "d", S * S, 0}, {"ad", o[1], "d", S * S, 0}, {"qd", o[2], "d", S * S, 0},
        {"r_surface", o[4], "d", ms * ms, 0}, {"frames", o[5], "d", T, 0}, {"r_frame", o[7], "d", mf * mf, 0},
        {"priors", o[8], "d", T * S * S, 1}, {"gains", o[9], "d", T * S * ms, 1},
        {"frame_gains", o[10], "d", F * S * mf, 1}, {"posterior", o[11], "d", S * S, 1},
    };
    int ok = 1;
    for (int i = 0; i < 10 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    double *work = ok ? malloc(3 * S * S * sizeof(double)) : NULL;
    if (ok && work == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    double innovation = NAN;
    if (ok) {
        const double *ad = a[1].view.buf, *qd = a[2].view.buf, *rs = a[3].view.buf, *frames = a[4].view.buf,
                     *rf = a[5].view.buf;
        double *pri = a[6].view.buf, *gains = a[7].view.buf, *fg = a[8].view.buf, *out = a[9].view.buf;
        double *t = work, *cur = work + S * S, *next = work + 2 * S * S;
        memcpy(cur, a[0].view.buf, S * S * sizeof(double));
        Py_ssize_t f = 0;
        for (Py_ssize_t j = 0; j < T && ok; j++) {
            double *pr = pri + j * S * S;
            innovation = cov_update(S, j > 0 || predict_first, cur, ad, qd, is, ms, rs, pr, next,
                                    gains + j * S * ms, t);
            double *sw = cur; cur = next; next = sw;
            for (long c = 0; c < (long)frames[j]; c++, f++) {
                if (f >= F) {
                    PyErr_SetString(PyExc_ValueError, "covariance_pass: more frames than frame_gains holds");
                    ok = 0;
                    break;
                }
                cov_update(S, 0, cur, ad, qd, ifr, mf, rf, cur, next, fg + f * S * mf, t);
                sw = cur; cur = next; next = sw;
            }
        }
        memcpy(out, cur, S * S * sizeof(double));
    }
    free(work);
    for (int i = 0; i < 10; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    return PyFloat_FromDouble(innovation);
}

/* The observer's state pass of one run (see state_pass_doc); tmp holds size doubles. */
typedef struct {
    Py_ssize_t B, S, R, F;   /* runs, filter size, ring length, frames */
    long first, k;
    int predict_first;
    const double *x_prev, *readings, *ad, *bd, *gains, *frame_step, *frame_gain, *frame_value;
    double innovation;
    double *priors;
} Pass;

static void pass_run(const Pass *ps, Py_ssize_t b, double *x, double *nis, double *tmp)
{
    Py_ssize_t S = ps->S, B = ps->B, speed = S / 2, bit = S - 2, f = 0;
    for (long i = ps->first; i <= ps->k; i++) {
        Py_ssize_t slot = (Py_ssize_t)(i % ps->R);
        double *pr = ps->priors + (slot * B + b) * S;
        const double *y = ps->readings + (slot * B + b) * 3;
        const double *src = i == ps->first ? ps->x_prev + b * S : x;
        if (i > ps->first || ps->predict_first) {
            double u = isfinite(y[2]) ? y[2] : 0.0;
            for (Py_ssize_t r = 0; r < S; r++) {
                double acc = 0.0;
                for (Py_ssize_t c = 0; c < S; c++)
                    acc += ps->ad[r * S + c] * src[c];
                tmp[r] = acc + u * ps->bd[r];
            }
            memcpy(pr, tmp, S * sizeof(double));
        } else if (ps->first == ps->k) {
            memcpy(pr, src, S * sizeof(double));
        }
        memcpy(x, pr, S * sizeof(double));
        const double *g = ps->gains + (i - ps->first) * S * 2;
        double v0 = y[0] - x[0], v1 = y[1] - x[speed];
        if (i == ps->k)
            *nis = v1 * v1 / ps->innovation;
        for (Py_ssize_t r = 0; r < S; r++)
            x[r] += g[2 * r] * v0 + g[2 * r + 1] * v1;
        for (; f < ps->F && (long)ps->frame_step[f] == i - ps->first; f++) {
            double v = ps->frame_value[f * B + b] - x[bit];
            for (Py_ssize_t r = 0; r < S; r++)
                x[r] += ps->frame_gain[f * S + r] * v;
        }
    }
}

/* The 11 arrays of a pass at a[0..10], in state_pass's order; checks the steps. */
static int pass_take(Pass *ps, Arg *a, PyObject **o)
{
    if (ps->B < 1 || ps->S < 7 || ps->S % 2 == 0 || ps->R < 1 || ps->first < 0 || ps->k < ps->first
        || ps->k - ps->first >= ps->R || ps->F < 0) {
        PyErr_SetString(PyExc_ValueError, "observer pass: bad sizes or steps (k - first must be below keep)");
        return -1;
    }
    Py_ssize_t B = ps->B, S = ps->S, R = ps->R, T = ps->k - ps->first + 1, F = ps->F;
    Arg spec[11] = {
        {"x_prev", o[0], "d", B * S, 0}, {"priors", o[1], "d", R * B * S, 1}, {"readings", o[2], "d", R * B * 3, 1},
        {"ad", o[3], "d", S * S, 0}, {"bd", o[4], "d", S, 0}, {"gains", o[5], "d", T * S * 2, 0},
        {"frame_step", o[6], "d", F, 0}, {"frame_gain", o[7], "d", F * S, 0}, {"frame_value", o[8], "d", F * B, 0},
        {"x", o[9], "d", B * S, 1}, {"nis", o[10], "d", B, 1},
    };
    for (int i = 0; i < 11; i++) {
        a[i] = spec[i];
        if (take_buffer(&a[i]) < 0)
            return -1;
    }
    ps->x_prev = a[0].view.buf; ps->priors = a[1].view.buf; ps->readings = a[2].view.buf;
    ps->ad = a[3].view.buf; ps->bd = a[4].view.buf; ps->gains = a[5].view.buf; ps->frame_step = a[6].view.buf;
    ps->frame_gain = a[7].view.buf; ps->frame_value = a[8].view.buf;
    return 0;
}

#define PASS_ARGS_DOC \
"keep, first, k, predict_first, n_frames, x_prev, priors, readings, ad, bd, gains, frame_step, frame_gain,\n" \
"frame_value, innovation, x, nis"
#define PASS_ARGS_TEXT \
"The observer's pass (drill_controller.observer_batch) runs from step first to step k with a shared\n" \
"covariance's gains: each step's prior (the step before predicted with ad, bd and the reading's drive\n" \
"torque, 0 if not finite) kept in the ring priors (keep, B, size) at the step modulo keep, then the\n" \
"surface update with gains[i - first] (size, 2) from the ring readings (keep, B, 3), then the step's\n" \
"frames in order (frame_step (F,): offsets from first, as float64; frame_gain (F, size); frame_value\n" \
"(F, B): each run's decoded bit speed). The prior of step first is x_prev predicted when\n" \
"predict_first is 1, x_prev itself when it is 0 and first == k, and the stored one otherwise. x (B,\n" \
"size) receives the estimates at k, nis each run's normalised table-speed innovation at k (over\n" \
"innovation).\n"

PyDoc_STRVAR(state_pass_doc,
"state_pass(batch, size, " PASS_ARGS_DOC ")\n--\n\n" PASS_ARGS_TEXT);

static PyObject *py_state_pass(PyObject *mod, PyObject *args)
{
    int batch, size, keep, predict_first, n_frames;
    long first, k;
    double innovation;
    PyObject *o[11];
    if (!PyArg_ParseTuple(args, "iiilliiOOOOOOOOOdOO", &batch, &size, &keep, &first, &k, &predict_first, &n_frames,
                          &o[0], &o[1], &o[2], &o[3], &o[4], &o[5], &o[6], &o[7], &o[8], &innovation, &o[9], &o[10]))
        return NULL;
    Pass ps = {batch, size, keep, n_frames, first, k, predict_first};
    ps.innovation = innovation;
    Arg a[11];
    memset(a, 0, sizeof a);
    int ok = pass_take(&ps, a, o) == 0;
    double *tmp = ok ? malloc(ps.S * sizeof(double)) : NULL;
    if (ok && tmp == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        double *X = a[9].view.buf, *nis = a[10].view.buf;
        for (Py_ssize_t b = 0; b < ps.B; b++)
            pass_run(&ps, b, X + b * ps.S, nis + b, tmp);
    }
    free(tmp);
    for (int i = 0; i < 11; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

/* Sensor parameters of sensed_step, as drill_plant.sensors.SurfaceSensors has them. */
enum { SN_ANGLE_NOISE, SN_SPEED_NOISE, SN_TORQUE_NOISE, SN_SPEED_BIAS, SN_TORQUE_BIAS, SN_ANGLE_Q, SN_SPEED_Q,
       SN_TORQUE_Q, SN_COUNT };

static double quantise(double value, double quantum)
{
    return quantum <= 0.0 ? value : quantum * nearbyint(value / quantum); /* half to even, as round() */
}

PyDoc_STRVAR(sensed_step_doc,
"sensed_step(batch, n_bodies, law_slots, time, x, applied, noise, sensors, field, sample, "
PASS_ARGS_DOC ", law_kind, law_params, law_state, slot, reset, out, held)\n"
"--\n\n"
"One control instant k of B runs whose laws read a rig's sensing (drill_controller.sensed_batch):\n"
"the surface sensors read each run's true state x (B, 2N+3) and drive torque applied (B,) with the\n"
"instant's noise draw (3,) and the sensor parameters (SurfaceSensors: angle, speed, torque noise,\n"
"speed and torque bias, angle, speed, torque quantum) into the ring readings' slot k; when sample is\n"
"1 the downhole tool samples each run's true bit speed into frame values out of field (low, high,\n"
"quantum, FrameField.encode; field[3..] receives nothing, sample_out is field's tail of B values);\n"
"then the observer's pass; then each run's law in slot[b] is reset where reset[b] and updated on the\n"
"table as read and the rest as estimated (as drill_controller.base.ControlLaw does for a run of one),\n"
"and held[b] takes its torque when finite.\n"
PASS_ARGS_TEXT);

static PyObject *py_sensed_step(PyObject *mod, PyObject *args)
{
    int batch, n, n_law, sample, keep, predict_first, n_frames;
    long first, k;
    double t, innovation;
    PyObject *o[23];
    if (!PyArg_ParseTuple(args, "iiidOOOOOiilliiOOOOOOOOOdOOOOOOOOO", &batch, &n, &n_law, &t, &o[11], &o[12],
                          &o[13], &o[14], &o[15], &sample, &keep, &first, &k, &predict_first, &n_frames, &o[0],
                          &o[1], &o[2], &o[3], &o[4], &o[5], &o[6], &o[7], &o[8], &innovation, &o[9], &o[10],
                          &o[16], &o[17], &o[18], &o[19], &o[20], &o[21], &o[22]))
        return NULL;
    if (n < 3 || n > 2048 || n_law < 1) {
        PyErr_SetString(PyExc_ValueError, "sensed_step: 3 to 2048 bodies and a law slot needed");
        return NULL;
    }
    Pass ps = {batch, 2 * n + 1, keep, n_frames, first, k, predict_first};
    ps.innovation = innovation;
    Py_ssize_t B = batch, N = n, M = 2 * n + 3, S = 2 * n + 1, L = n_law;
    Arg a[23];
    memset(a, 0, sizeof a);
    int ok = pass_take(&ps, a, o) == 0;
    if (ok) {
        Arg rest[12] = {
            {"x", o[11], "d", B * M, 0}, {"applied", o[12], "d", B, 0}, {"noise", o[13], "d", 3, 0},
            {"sensors", o[14], "d", SN_COUNT, 0}, {"field", o[15], "d", 3 + B, 1},
            {"law_kind", o[16], "b", B * L, 0}, {"law_params", o[17], "d", B * L * LAW_PARAM_SIZE, 0},
            {"law_state", o[18], "d", B * L * LAW_STATE_SIZE, 1}, {"slot", o[19], "b", B, 0},
            {"reset", o[20], "b", B, 0}, {"out", o[21], "d", B * 5, 1}, {"held", o[22], "d", B, 1},
        };
        for (int i = 0; i < 12 && ok; i++) {
            a[11 + i] = rest[i];
            ok = take_buffer(&a[11 + i]) == 0;
        }
    }
    double *tmp = ok ? malloc(S * sizeof(double)) : NULL;
    if (ok && tmp == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        const double *X = a[11].view.buf, *applied = a[12].view.buf, *nz = a[13].view.buf, *sn = a[14].view.buf;
        const double *params = a[17].view.buf;
        double *field = a[15].view.buf, *E = a[9].view.buf, *nis = a[10].view.buf;
        double *state = a[18].view.buf, *out = a[21].view.buf, *held = a[22].view.buf;
        double *rd = (double *)ps.readings + (Py_ssize_t)(k % keep) * B * 3;
        const signed char *kind = a[16].view.buf, *slot = a[19].view.buf, *reset = a[20].view.buf;
        for (Py_ssize_t b = 0; b < B && ok; b++) {
            const double *x = X + b * M;
            double *y = rd + 3 * b, *e = E + b * S;
            y[0] = quantise(x[0] + sn[SN_ANGLE_NOISE] * nz[0], sn[SN_ANGLE_Q]);
            y[1] = quantise(x[N] + sn[SN_SPEED_BIAS] + sn[SN_SPEED_NOISE] * nz[1], sn[SN_SPEED_Q]);
            y[2] = quantise(applied[b] + sn[SN_TORQUE_BIAS] + sn[SN_TORQUE_NOISE] * nz[2], sn[SN_TORQUE_Q]);
            if (sample) {
                double v = x[2 * N - 1], lo = field[0], hi = field[1], q = field[2];
                field[3 + b] = isfinite(v) ? lo + nearbyint(((v < lo ? lo : (v > hi ? hi : v)) - lo) / q) * q : NAN;
            }
            pass_run(&ps, b, e, nis + b, tmp);
            int finite = isfinite(y[0]) && isfinite(y[1]);
            for (Py_ssize_t i = 1; i < 2 * N && finite; i++)
                finite = i == N || isfinite(e[i]);
            if (slot[b] < 0)
                continue;
            if (slot[b] >= L || kind[b * L + slot[b]] < 0 || kind[b * L + slot[b]] >= LAW_COUNT) {
                PyErr_Format(PyExc_ValueError, "sensed_step: run %zd has slot %d of %zd or an unknown law", b,
                             (int)slot[b], L);
                ok = 0;
                break;
            }
            /* the law's measurement: the table as read, the rest as estimated */
            double mv[5] = {y[1], y[0] - e[1], e[N + 1], e[2 * N - 1], y[0]};
            Py_ssize_t j = b * L + slot[b];
            if (reset[b])
                law_reset(kind[j], params + j * LAW_PARAM_SIZE, state + j * LAW_STATE_SIZE, t, mv, y[2]);
            LawOutput lo;
            law_update(kind[j], params + j * LAW_PARAM_SIZE, state + j * LAW_STATE_SIZE, t, mv, finite, &lo);
            double *o5 = out + 5 * b;
            o5[0] = lo.torque; o5[1] = lo.sliding_surface; o5[2] = lo.equivalent; o5[3] = lo.switching;
            o5[4] = lo.rejected;
            if (isfinite(lo.torque))
                held[b] = lo.torque;
        }
    }
    free(tmp);
    for (int i = 0; i < 23; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

#endif
