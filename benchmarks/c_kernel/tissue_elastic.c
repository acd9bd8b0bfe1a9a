/* C reference of the babt tissue element update, for benchmarking the numba kernel.
 *
 * Same algorithm and data layout as solver/kernels/tissue.py restricted to the ELASTIC
 * material (p = K (V0/V - 1), hypoelastic shear with the Jaumann rate), LS-DYNA bulk
 * viscosity q and the Flanagan-Belytschko stiffness hourglass control with
 * M_hg = 2 G + hg_bulk K_t; energies booked in ledger[1..3] as in the numba kernel.
 * Arrays are C-contiguous float64 (int64 for conn); hist has n_hist columns with the
 * reference volume in column 0 and the elastic deviator in columns 5..8.
 * Build: cc -O3 -march=native -ffp-contract=off -shared -fPIC tissue_elastic.c -o libtissue_elastic.so -lm
 */
#include <math.h>
#include <stdint.h>

double tissue_forces_elastic(const double *x, const double *v, const int64_t *conn, int64_t ne,
                             double rho0, double kb, double g, double hg_bulk, double *stress,
                             double *hist, int64_t n_hist, double *hg, double q1, double q2,
                             double hg_coef, double dt, double *f, double *ledger,
                             double *elem_p, double *elem_vm, int64_t *status) {
    double hdt = 0.5 * dt, dt_min = 1e30, w_int = 0.0, w_q = 0.0, w_hg = 0.0;
    for (int64_t e = 0; e < ne; e++) {
        const int64_t *c = conn + 4 * e;
        int64_t n1 = c[0], n2 = c[1], n3 = c[2], n4 = c[3];
        double vr1 = v[2 * n1], vr2 = v[2 * n2], vr3 = v[2 * n3], vr4 = v[2 * n4];
        double vz1 = v[2 * n1 + 1], vz2 = v[2 * n2 + 1], vz3 = v[2 * n3 + 1], vz4 = v[2 * n4 + 1];
        double r1 = x[2 * n1], r2 = x[2 * n2], r3 = x[2 * n3], r4 = x[2 * n4];
        double z1 = x[2 * n1 + 1], z2 = x[2 * n2 + 1], z3 = x[2 * n3 + 1], z4 = x[2 * n4 + 1];
        double r13 = (r1 - r3) - hdt * (vr1 - vr3), r24 = (r2 - r4) - hdt * (vr2 - vr4);
        double z13 = (z1 - z3) - hdt * (vz1 - vz3), z24 = (z2 - z4) - hdt * (vz2 - vz4);
        double a2h = r13 * z24 - r24 * z13;
        double rbar_h = 0.25 * (r1 + r2 + r3 + r4) - hdt * 0.25 * (vr1 + vr2 + vr3 + vr4);
        double vr13 = vr1 - vr3, vr24 = vr2 - vr4, vz13 = vz1 - vz3, vz24 = vz2 - vz4;
        if (!(a2h > 0.0 && rbar_h > 0.0)) {
            if (status[0] == 0) { status[0] = isnan(a2h + rbar_h) ? 2 : 1; status[1] = e; }
            continue;
        }
        double inv = 1.0 / a2h;
        double d_rr = (z24 * vr13 - z13 * vr24) * inv;
        double dvr_dz = (-r24 * vr13 + r13 * vr24) * inv;
        double dvz_dr = (z24 * vz13 - z13 * vz24) * inv;
        double d_zz = (-r24 * vz13 + r13 * vz24) * inv;
        double d_tt = 0.25 * (vr1 + vr2 + vr3 + vr4) / rbar_h;
        double d_rz = 0.5 * (dvr_dz + dvz_dr);
        double wdt = 0.5 * (dvr_dz - dvz_dr) * dt;
        double tr_d = d_rr + d_zz + d_tt;
        double vol_h = 0.5 * rbar_h * a2h;
        r13 = r1 - r3; r24 = r2 - r4; z13 = z1 - z3; z24 = z2 - z4;
        double a2 = r13 * z24 - r24 * z13, area = 0.5 * a2;
        double rbar = 0.25 * (r1 + r2 + r3 + r4), vol = rbar * area;
        double *h = hist + n_hist * e;
        double jac = vol / h[0];
        if (!(area > 0.0 && jac > 0.0)) {
            if (status[0] == 0) { status[0] = isnan(area + jac) ? 2 : 1; status[1] = e; }
            continue;
        }
        double *s = stress + 4 * e;
        double s0_rr = s[0], s0_zz = s[1], s0_tt = s[2], s0_rz = s[3];
        /* ELASTIC law */
        double tr3 = tr_d / 3.0, e_rr = d_rr - tr3, e_zz = d_zz - tr3, e_tt = d_tt - tr3;
        double p = kb * (1.0 / jac - 1.0);
        double g2 = 2.0 * g * dt;
        double a_rr = h[5], a_zz = h[6], a_rz = h[8], rot = 2.0 * wdt * a_rz;
        double n_rr = a_rr + rot + g2 * e_rr, n_zz = a_zz - rot + g2 * e_zz;
        double n_tt = h[7] + g2 * e_tt, n_rz = a_rz + wdt * (a_zz - a_rr) + g2 * d_rz;
        h[5] = n_rr; h[6] = n_zz; h[7] = n_tt; h[8] = n_rz;
        double k_t = kb / jac, m_wave = k_t + 4.0 / 3.0 * g, m_hg = 2.0 * g + hg_bulk * k_t;
        double s_rr = n_rr - p, s_zz = n_zz - p, s_tt = n_tt - p, s_rz = n_rz;
        s[0] = s_rr; s[1] = s_zz; s[2] = s_tt; s[3] = s_rz;
        /* q and step */
        double rho = rho0 / jac, cs = sqrt(m_wave / rho);
        double dg1 = r13 * r13 + z13 * z13, dg2 = r24 * r24 + z24 * z24;
        double length = area / sqrt(dg1 > dg2 ? dg1 : dg2);
        double q = tr_d < 0.0 ? rho * length * (q1 * length * tr_d * tr_d - q2 * cs * tr_d) : 0.0;
        double qq = q2 * cs + q1 * length * fabs(tr_d);
        double dt_e = length / (qq + sqrt(qq * qq + cs * cs));
        double q_old = h[4];
        h[4] = q;
        w_int += ((s0_rr + s_rr) * d_rr + (s0_zz + s_zz) * d_zz + (s0_tt + s_tt) * d_tt +
                  2.0 * (s0_rz + s_rz) * d_rz) * (hdt * vol_h);
        w_q -= (q_old + q) * tr_d * (hdt * vol_h);
        inv = 1.0 / a2;
        double br1 = z24 * inv, br2 = -z13 * inv, bz1 = -r24 * inv, bz2 = r13 * inv;
        double f_rr = s_rr - q, f_zz = s_zz - q;
        double t_r1 = vol * (f_rr * br1 + s_rz * bz1), t_r2 = vol * (f_rr * br2 + s_rz * bz2);
        double t_z1 = vol * (s_rz * br1 + f_zz * bz1), t_z2 = vol * (s_rz * br2 + f_zz * bz2);
        double hoop = 0.25 * area * (s_tt - q);
        double hr = r1 - r2 + r3 - r4, hz = z1 - z2 + z3 - z4;
        double g1 = 0.25 * (1.0 - hr * br1 - hz * bz1), gg2 = 0.25 * (-1.0 - hr * br2 - hz * bz2);
        double g3 = 0.25 * (1.0 + hr * br1 + hz * bz1), g4 = 0.25 * (-1.0 + hr * br2 + hz * bz2);
        double qd_r = g1 * vr1 + gg2 * vr2 + g3 * vr3 + g4 * vr4;
        double qd_z = g1 * vz1 + gg2 * vz2 + g3 * vz3 + g4 * vz4;
        double k_hg = hg_coef * m_hg * vol * 2.0 * (br1 * br1 + br2 * br2 + bz1 * bz1 + bz2 * bz2);
        double *hq = hg + 2 * e;
        double h_r0 = hq[0] + wdt * hq[1], h_z0 = hq[1] - wdt * hq[0];
        double h_r = h_r0 + dt * k_hg * qd_r, h_z = h_z0 + dt * k_hg * qd_z;
        hq[0] = h_r; hq[1] = h_z;
        w_hg += hdt * ((h_r0 + h_r) * qd_r + (h_z0 + h_z) * qd_z);
        f[2 * n1] -= t_r1 + hoop + h_r * g1;
        f[2 * n2] -= t_r2 + hoop + h_r * gg2;
        f[2 * n3] -= -t_r1 + hoop + h_r * g3;
        f[2 * n4] -= -t_r2 + hoop + h_r * g4;
        f[2 * n1 + 1] -= t_z1 + h_z * g1;
        f[2 * n2 + 1] -= t_z2 + h_z * gg2;
        f[2 * n3 + 1] -= -t_z1 + h_z * g3;
        f[2 * n4 + 1] -= -t_z2 + h_z * g4;
        elem_p[e] = p;
        double d1 = s_rr - s_zz, d2 = s_zz - s_tt, d3 = s_tt - s_rr;
        double vm = sqrt(0.5 * (d1 * d1 + d2 * d2 + d3 * d3) + 3.0 * s_rz * s_rz);
        elem_vm[e] = vm;
        if (!isfinite(p + vm + q + dt_e + h_r + h_z) && status[0] == 0) {
            status[0] = 2; status[1] = e;
        }
        if (dt_e < dt_min) dt_min = dt_e;
    }
    ledger[1] += w_int;
    ledger[2] += w_q;
    ledger[3] += w_hg;
    return dt_min;
}

/* n_rep calls in a loop (no Python call overhead in the timing). */
double tissue_forces_elastic_repeat(int64_t n_rep, const double *x, const double *v,
                                    const int64_t *conn, int64_t ne, double rho0, double kb,
                                    double g, double hg_bulk, double *stress, double *hist,
                                    int64_t n_hist, double *hg, double q1, double q2,
                                    double hg_coef, double dt, double *f, double *ledger,
                                    double *elem_p, double *elem_vm, int64_t *status) {
    double out = 0.0;
    for (int64_t i = 0; i < n_rep; i++)
        out = tissue_forces_elastic(x, v, conn, ne, rho0, kb, g, hg_bulk, stress, hist, n_hist,
                                    hg, q1, q2, hg_coef, dt, f, ledger, elem_p, elem_vm, status);
    return out;
}
