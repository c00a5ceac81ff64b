// Real orthonormal SH up to PRT_ORDER in prtkit's convention (docs/conventions.md):
// index k = l(l+1)+m, no Condon-Shortley phase, +Y polar axis.  The GLSL twin of
// prtkit.sh.eval_basis: the same normalised associated-Legendre recurrence in the
// relabelled math frame (x_m, y_m, z_m) = (z, x, y), azimuth kept as Re/Im (x_m + i y_m)^m.
//
// Needs PRT_ORDER (1..8) defined by the host.

void prtEvalSH(vec3 d, out float y[PRT_ORDER * PRT_ORDER]) {
    float xm = d.z, ym = d.x, zm = d.y;
    float cm = 1.0, sm = 0.0;
    float qmm = 0.28209479177387814;  // sqrt(1 / 4 pi)
    for (int m = 0; m < PRT_ORDER; ++m) {
        if (m > 0) {
            qmm *= sqrt(float(2 * m + 1) / float(2 * m));
            float c2 = xm * cm - ym * sm;
            sm = xm * sm + ym * cm;
            cm = c2;
        }
        float qPrev2 = 0.0, qPrev = qmm;
        for (int l = m; l < PRT_ORDER; ++l) {
            float q;
            if (l == m) {
                q = qmm;
            } else if (l == m + 1) {
                q = sqrt(float(2 * m + 3)) * zm * qmm;
            } else {
                float fl = float(l), fm = float(m);
                float a = sqrt((4.0 * fl * fl - 1.0) / (fl * fl - fm * fm));
                float b = sqrt(((fl - 1.0) * (fl - 1.0) - fm * fm) / (4.0 * (fl - 1.0) * (fl - 1.0) - 1.0));
                q = a * (zm * qPrev - b * qPrev2);
            }
            if (l > m) {
                qPrev2 = qPrev;
                qPrev = q;
            }
            int base = l * (l + 1);
            if (m == 0) {
                y[base] = q;
            } else {
                y[base + m] = q * 1.4142135623730951 * cm;
                y[base - m] = q * 1.4142135623730951 * sm;
            }
        }
    }
}
