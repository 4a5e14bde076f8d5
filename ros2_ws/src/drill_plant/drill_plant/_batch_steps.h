/*
 * Compiled steps for batches stepped from Python (drill_controller.sensed_batch): the laws of B
 * runs at one instant, the shared covariance step of a batch's observer, and one control instant
 * of B runs on a rig's sensing (sensors, observer, laws). Included by _hybrid_core.c after its
 * argument helpers (Arg, take_buffer) and the law kernels (_control_laws.h).
 */
#ifndef DRILL_BATCH_STEPS_H
#define DRILL_BATCH_STEPS_H

PyDoc_STRVAR(laws_step_doc,
"laws_step(batch, law_slots, time, law_kind, law_params, law_state, slot, reset, measurement, applied, finite, out)\n"
"--\n\n"
"One control instant of B runs' laws, each run's law in slot[b] (-1: none, out untouched):\n"
"reset first where reset[b] (from its measurement and applied[b], the torque acting: bumpless),\n"
"then updated, as drill_controller.base.ControlLaw.reset and update do for a run of one.\n"
"law_kind (B, L) int8, law_params (B, L, LAW_PARAM_SIZE), law_state (B, L, LAW_STATE_SIZE)\n"
"(updated in place), slot, reset, finite (B,) int8, measurement (B, 5): table_speed,\n"
"table_twist, pipe_speed, bit_speed, table_angle; out (B, 5): torque, sliding_surface,\n"
"equivalent, switching, input_rejected.");

static PyObject *py_laws_step(PyObject *mod, PyObject *args)
{
    int batch, n_law;
    double t;
    PyObject *o[9];
    if (!PyArg_ParseTuple(args, "iidOOOOOOOOO", &batch, &n_law, &t, &o[0], &o[1], &o[2], &o[3], &o[4], &o[5],
                          &o[6], &o[7], &o[8]))
        return NULL;
    if (batch < 1 || n_law < 1) {
        PyErr_SetString(PyExc_ValueError, "laws_step: batch and law_slots must be >= 1");
        return NULL;
    }
    Py_ssize_t B = batch, L = n_law;
    Arg a[9] = {
        {"law_kind", o[0], "b", B * L, 0}, {"law_params", o[1], "d", B * L * LAW_PARAM_SIZE, 0},
        {"law_state", o[2], "d", B * L * LAW_STATE_SIZE, 1}, {"slot", o[3], "b", B, 0},
        {"reset", o[4], "b", B, 0}, {"measurement", o[5], "d", B * 5, 0}, {"applied", o[6], "d", B, 0},
        {"finite", o[7], "b", B, 0}, {"out", o[8], "d", B * 5, 1},
    };
    int ok = 1;
    for (int i = 0; i < 9 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    if (ok) {
        const signed char *kind = a[0].view.buf, *slot = a[3].view.buf, *reset = a[4].view.buf,
                          *finite = a[7].view.buf;
        const double *params = a[1].view.buf, *mv = a[5].view.buf, *applied = a[6].view.buf;
        double *state = a[2].view.buf, *out = a[8].view.buf;
        for (Py_ssize_t b = 0; b < B && ok; b++) {
            if (slot[b] < 0)
                continue;
            if (slot[b] >= L || kind[b * L + slot[b]] < 0 || kind[b * L + slot[b]] >= LAW_COUNT) {
                PyErr_Format(PyExc_ValueError, "laws_step: run %zd has slot %d of %zd or an unknown law", b,
                             (int)slot[b], L);
                ok = 0;
                break;
            }
            Py_ssize_t j = b * L + slot[b];
            if (reset[b])
                law_reset(kind[j], params + j * LAW_PARAM_SIZE, state + j * LAW_STATE_SIZE, t, mv + 5 * b,
                          applied[b]);
            LawOutput lo;
            law_update(kind[j], params + j * LAW_PARAM_SIZE, state + j * LAW_STATE_SIZE, t, mv + 5 * b,
                       finite[b] != 0, &lo);
            double *o5 = out + 5 * b;
            o5[0] = lo.torque; o5[1] = lo.sliding_surface; o5[2] = lo.equivalent; o5[3] = lo.switching;
            o5[4] = lo.rejected;
        }
    }
    for (int i = 0; i < 9; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

PyDoc_STRVAR(covariance_step_doc,
"covariance_step(size, predict, p, ad, qd, index, r, prior, posterior, gain)\n"
"--\n\n"
"One step of a Kalman filter's covariance (drill_controller.observer_batch): prior = ad p ad' + qd\n"
"(prior = p when predict is 0), then the update observing the states index (1 or 2 of them, int8)\n"
"with noise covariance r: gain = prior H' (H prior H' + r)^-1 (size, m), posterior in Joseph form\n"
"(I - gain H) prior (I - gain H)' + gain r gain'. Returns H prior H' + r's first diagonal term of\n"
"the second observed state (the table-speed innovation variance) when m is 2, else the first.");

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
    Py_ssize_t S = size;
    Py_buffer ib;
    if (PyObject_GetBuffer(o[3], &ib, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return NULL;
    Py_ssize_t m = ib.len;
    int idx[2] = {0, 0};
    int bad = ib.itemsize != 1 || ib.format == NULL || strcmp(ib.format, "b") != 0 || m < 1 || m > 2;
    for (Py_ssize_t c = 0; c < m && !bad; c++) {
        idx[c] = ((const signed char *)ib.buf)[c];
        bad = idx[c] < 0 || idx[c] >= S;
    }
    PyBuffer_Release(&ib);
    if (bad) {
        PyErr_SetString(PyExc_ValueError, "covariance_step: index must be 1 or 2 int8 states of the filter");
        return NULL;
    }
    Arg a[7] = {
        {"p", o[0], "d", S * S, 0}, {"ad", o[1], "d", S * S, 0}, {"qd", o[2], "d", S * S, 0},
        {"r", o[4], "d", m * m, 0}, {"prior", o[5], "d", S * S, 1}, {"posterior", o[6], "d", S * S, 1},
        {"gain", o[7], "d", S * m, 1},
    };
    int ok = 1;
    for (int i = 0; i < 7 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    double *t = ok ? malloc(2 * S * S * sizeof(double)) : NULL;
    if (ok && t == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    double innovation = NAN;
    if (ok) {
        const double *p = a[0].view.buf, *ad = a[1].view.buf, *qd = a[2].view.buf, *r = a[3].view.buf;
        double *pr = a[4].view.buf, *post = a[5].view.buf, *g = a[6].view.buf, *u = t + S * S;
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
        } else {
            memcpy(pr, p, S * S * sizeof(double));
        }
        /* s = H prior H' + r (m x m); gain' = s^-1 H prior, by elimination with partial pivoting */
        double sm[4], hp[2 * 4096];
        for (Py_ssize_t c = 0; c < m; c++) {
            for (Py_ssize_t d = 0; d < m; d++)
                sm[c * m + d] = pr[idx[c] * S + idx[d]] + r[c * m + d];
            memcpy(hp + c * S, pr + idx[c] * S, S * sizeof(double));
        }
        innovation = sm[(m - 1) * m + (m - 1)];
        if (m == 1) {
            for (Py_ssize_t j = 0; j < S; j++)
                g[j] = hp[j] / sm[0];
        } else {
            int r0 = fabs(sm[0]) >= fabs(sm[2]) ? 0 : 1, r1 = 1 - r0;
            double a00 = sm[r0 * 2], a01 = sm[r0 * 2 + 1], a10 = sm[r1 * 2], a11 = sm[r1 * 2 + 1];
            double l = a10 / a00, u11 = a11 - l * a01;
            for (Py_ssize_t j = 0; j < S; j++) {
                double b0 = hp[r0 * S + j], b1 = hp[r1 * S + j];
                double x1 = (b1 - l * b0) / u11;
                g[j * 2 + 1] = x1;
                g[j * 2] = (b0 - a01 * x1) / a00;
            }
        }
        /* A = I - gain H; posterior = A prior A' + gain r gain' */
        for (Py_ssize_t i = 0; i < S; i++)
            for (Py_ssize_t j = 0; j < S; j++) {
                double acc = 0.0;
                for (Py_ssize_t l = 0; l < S; l++) {
                    double ail = (i == l ? 1.0 : 0.0);
                    for (Py_ssize_t c = 0; c < m; c++)
                        if (l == idx[c]) ail -= g[i * m + c];
                    acc += ail * pr[l * S + j];
                }
                u[i * S + j] = acc;
            }
        for (Py_ssize_t i = 0; i < S; i++)
            for (Py_ssize_t j = 0; j < S; j++) {
                double acc = 0.0;
                for (Py_ssize_t l = 0; l < S; l++) {
                    double ajl = (j == l ? 1.0 : 0.0);
                    for (Py_ssize_t c = 0; c < m; c++)
                        if (l == idx[c]) ajl -= g[j * m + c];
                    acc += u[i * S + l] * ajl;
                }
                double grg = 0.0;
                for (Py_ssize_t c = 0; c < m; c++)
                    for (Py_ssize_t d = 0; d < m; d++)
                        grg += g[i * m + c] * r[c * m + d] * g[j * m + d];
                post[i * S + j] = acc + grg;
            }
    }
    free(t);
    for (int i = 0; i < 7; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    return PyFloat_FromDouble(innovation);
}

/* Sensor parameters of sensed_step, as drill_plant.sensors.SurfaceSensors has them. */
enum { SN_ANGLE_NOISE, SN_SPEED_NOISE, SN_TORQUE_NOISE, SN_SPEED_BIAS, SN_TORQUE_BIAS, SN_ANGLE_Q, SN_SPEED_Q,
       SN_TORQUE_Q, SN_COUNT };

static double quantise(double value, double quantum)
{
    return quantum <= 0.0 ? value : quantum * nearbyint(value / quantum); /* half to even, as round() */
}

PyDoc_STRVAR(sensed_step_doc,
"sensed_step(batch, n_bodies, law_slots, time, predict, x, applied, noise, sensors, reading, ad, bd, gain,\n"
"            innovation, estimate, prior, nis, law_kind, law_params, law_state, slot, reset, out, held)\n"
"--\n\n"
"One control instant of B runs whose laws read a rig's sensing, when no telemetry frame is to be\n"
"filtered (drill_controller.sensed_batch): the surface sensors read each run's true state x (B, 2N+3)\n"
"and drive torque applied (B,) with the instant's noise draw (3,) and the sensor parameters\n"
"(SurfaceSensors: angle, speed, torque noise, speed and torque bias, angle, speed, torque quantum)\n"
"into reading (B, 3); the observer predicts each estimate (B, 2N+1) with ad, bd (skipped when\n"
"predict is 0), keeps it in prior, and updates it with the shared gain (2N+1, 2) from the reading's\n"
"table angle and speed (nis: the normalised table-speed innovation, over innovation); each run's law\n"
"in slot[b] is reset where reset[b] and updated on the table as read and the rest as estimated (as\n"
"laws_step); held[b] takes its torque when finite.");

static PyObject *py_sensed_step(PyObject *mod, PyObject *args)
{
    int batch, n, n_law, predict;
    double t, innovation;
    PyObject *o[19];
    if (!PyArg_ParseTuple(args, "iiidiOOOOOOOOdOOOOOOOOOO", &batch, &n, &n_law, &t, &predict, &o[0], &o[1], &o[2],
                          &o[3], &o[4], &o[5], &o[6], &o[7], &innovation, &o[8], &o[9], &o[10], &o[11], &o[12],
                          &o[13], &o[14], &o[15], &o[16], &o[17]))
        return NULL;
    if (batch < 1 || n < 3 || n > 2048 || n_law < 1) {
        PyErr_SetString(PyExc_ValueError, "sensed_step: batch >= 1, 3 to 2048 bodies and a law slot needed");
        return NULL;
    }
    Py_ssize_t B = batch, N = n, M = 2 * n + 3, S = 2 * n + 1, L = n_law;
    Arg a[18] = {
        {"x", o[0], "d", B * M, 0}, {"applied", o[1], "d", B, 0}, {"noise", o[2], "d", 3, 0},
        {"sensors", o[3], "d", SN_COUNT, 0}, {"reading", o[4], "d", B * 3, 1},
        {"ad", o[5], "d", S * S, 0}, {"bd", o[6], "d", S, 0}, {"gain", o[7], "d", S * 2, 0},
        {"estimate", o[8], "d", B * S, 1}, {"prior", o[9], "d", B * S, 1}, {"nis", o[10], "d", B, 1},
        {"law_kind", o[11], "b", B * L, 0}, {"law_params", o[12], "d", B * L * LAW_PARAM_SIZE, 0},
        {"law_state", o[13], "d", B * L * LAW_STATE_SIZE, 1}, {"slot", o[14], "b", B, 0},
        {"reset", o[15], "b", B, 0}, {"out", o[16], "d", B * 5, 1}, {"held", o[17], "d", B, 1},
    };
    int ok = 1;
    for (int i = 0; i < 18 && ok; i++)
        ok = take_buffer(&a[i]) == 0;
    double *tmp = ok ? malloc(S * sizeof(double)) : NULL;
    if (ok && tmp == NULL) {
        PyErr_NoMemory();
        ok = 0;
    }
    if (ok) {
        const double *X = a[0].view.buf, *applied = a[1].view.buf, *nz = a[2].view.buf, *sn = a[3].view.buf;
        const double *ad = a[5].view.buf, *bd = a[6].view.buf, *g = a[7].view.buf, *params = a[12].view.buf;
        double *rd = a[4].view.buf, *E = a[8].view.buf, *prior = a[9].view.buf, *nis = a[10].view.buf;
        double *state = a[13].view.buf, *out = a[16].view.buf, *held = a[17].view.buf;
        const signed char *kind = a[11].view.buf, *slot = a[14].view.buf, *reset = a[15].view.buf;
        for (Py_ssize_t b = 0; b < B && ok; b++) {
            const double *x = X + b * M;
            double *y = rd + 3 * b, *e = E + b * S, *pr = prior + b * S;
            y[0] = quantise(x[0] + sn[SN_ANGLE_NOISE] * nz[0], sn[SN_ANGLE_Q]);
            y[1] = quantise(x[N] + sn[SN_SPEED_BIAS] + sn[SN_SPEED_NOISE] * nz[1], sn[SN_SPEED_Q]);
            y[2] = quantise(applied[b] + sn[SN_TORQUE_BIAS] + sn[SN_TORQUE_NOISE] * nz[2], sn[SN_TORQUE_Q]);
            if (predict) {
                double u = isfinite(y[2]) ? y[2] : 0.0;
                for (Py_ssize_t i = 0; i < S; i++) {
                    double acc = 0.0;
                    for (Py_ssize_t j = 0; j < S; j++)
                        acc += ad[i * S + j] * e[j];
                    tmp[i] = acc + u * bd[i];
                }
                memcpy(e, tmp, S * sizeof(double));
            }
            memcpy(pr, e, S * sizeof(double));
            double v0 = y[0] - e[0], v1 = y[1] - e[N];
            nis[b] = v1 * v1 / innovation;
            int finite = isfinite(y[0]) && isfinite(y[1]);
            for (Py_ssize_t i = 0; i < S; i++) {
                e[i] += g[2 * i] * v0 + g[2 * i + 1] * v1;
                if (i < 2 * N)
                    finite = finite && isfinite(e[i]);
            }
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
    for (int i = 0; i < 18; i++)
        if (a[i].held)
            PyBuffer_Release(&a[i].view);
    if (!ok)
        return NULL;
    Py_RETURN_NONE;
}

#endif
