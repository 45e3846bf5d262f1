#include "sextant/maps/generating_function.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "sextant/core/error.hpp"
#include "sextant/maps/tpsa.hpp"

namespace sextant {
namespace {
/// rows[r] = sum_i coef[i * stride + r] m_i(a) over the first n monomials m_i of the
/// graded order, evaluated on the series a (a composition of polynomials).
void compose(const double* coef, int stride, int rows, int n, const Tps (&a)[tpsa::kVars], Tps* out) {
  const auto& t = tpsa::tables();
  std::vector<Tps> m(static_cast<std::size_t>(n));
  m[0] = Tps(1.0);
  for (int r = 0; r < rows; ++r) out[r] = Tps(coef[r]);
  for (int i = 1; i < n; ++i) {
    m[static_cast<std::size_t>(i)] = m[static_cast<std::size_t>(t.parent[i])] * a[t.last_var[i]];
    for (int r = 0; r < rows; ++r)
      if (const double c = coef[i * stride + r]; c != 0.0) out[r] += m[static_cast<std::size_t>(i)] * c;
  }
}

double weighted_max(const Tps& a) { return vnorm(a).constant(); }
}  // namespace

namespace {
// (x, px), (y, py): the canonical pairs of the 4x4 block.
constexpr double kJ[4][4] = {{0, 1, 0, 0}, {-1, 0, 0, 0}, {0, 0, 0, 1}, {0, 0, -1, 0}};

/// max |A^T J A - J|, and D = A^T J A - J.
double symplectic_defect(const double (&A)[4][4], double (&D)[4][4]) {
  double worst = 0.0;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      double s = 0.0;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) s += A[i][r] * kJ[i][j] * A[j][c];
      D[r][c] = s - kJ[r][c];
      worst = std::max(worst, std::abs(D[r][c]));
    }
  return worst;
}
}  // namespace

SymplecticLinear symplectic_linear_part(const SegmentMap& map) {
  SymplecticLinear L;
  const double* c = map.coef.data();
  auto lin = [&](int row, int var) { return c[(1 + var) * kMapOutputs + row]; };
  for (int r = 0; r < 4; ++r) {
    for (int v = 0; v < 4; ++v) L.A[r][v] = lin(r, v);
    L.d[r] = lin(r, 4);
  }
  L.b = lin(4, 4);
  // Newton's correction towards the symplectic group: with D = A^T J A - J (small,
  // antisymmetric), A (1 + J D / 2) has the defect O(D^2).
  double D[4][4];
  L.correction = symplectic_defect(L.A, D);
  for (int it = 0; it < 4; ++it) {
    double E[4][4], An[4][4];
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) {
        double s = r == k ? 1.0 : 0.0;
        for (int j = 0; j < 4; ++j) s += 0.5 * kJ[r][j] * D[j][k];
        E[r][k] = s;
      }
    for (int r = 0; r < 4; ++r)
      for (int k = 0; k < 4; ++k) {
        double s = 0.0;
        for (int j = 0; j < 4; ++j) s += L.A[r][j] * E[j][k];
        An[r][k] = s;
      }
    std::copy(&An[0][0], &An[0][0] + 16, &L.A[0][0]);
    symplectic_defect(L.A, D);
  }
  // a = -A^T J d: the (x, px, y, py) -> tau row that makes the 6x6 map symplectic.
  for (int r = 0; r < 4; ++r) {
    double s = 0.0;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) s += L.A[i][r] * kJ[i][j] * L.d[j];
    L.a[r] = -s;
  }
  // A^-1 = -J A^T J.
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) {
      double s = 0.0;
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) s -= kJ[r][i] * L.A[j][i] * kJ[j][k];
      L.Ainv[r][k] = s;
    }
  return L;
}

GeneratingFunction generating_function(const SegmentMap& map, const SymplecticLinear& L) {
  const tpsa::OrderScope scope(map.order);
  const auto& t = tpsa::tables();
  const int n = map.monomials;
  // N = L^-1 o map, rows 0 X, 1 Px, 2 Y, 3 Py, 4 T - tau (stride kMixedOutputs):
  // (X, Px, Y, Py) -> A^-1 ((X, Px, Y, Py) - d ptau), A^-1 = -J A^T J; T -> T - a . N4 - b ptau.
  const auto& Ainv = L.Ainv;
  constexpr int kPtau = 1 + 4;  // the monomial ptau
  std::vector<double> nrows(static_cast<std::size_t>(n) * kMixedOutputs, 0.0);
  for (int k = 0; k < n; ++k) {
    double m4[4];
    for (int j = 0; j < 4; ++j)
      m4[j] = map.coef[static_cast<std::size_t>(k) * kMapOutputs + j] - (k == kPtau ? L.d[j] : 0.0);
    double* out = &nrows[static_cast<std::size_t>(k) * kMixedOutputs];
    double tau = map.coef[static_cast<std::size_t>(k) * kMapOutputs + 4] - (k == kPtau ? L.b : 0.0);
    for (int r = 0; r < 4; ++r) {
      double s = 0.0;
      for (int j = 0; j < 4; ++j) s += Ainv[r][j] * m4[j];
      out[r] = s;
      tau -= L.a[r] * s;
    }
    out[4] = tau;
  }
  const double* c = nrows.data();
  // Rows 0 X, 1 Px, 2 Y, 3 Py, 4 T - tau; variable v's linear coefficient is monomial
  // 1 + v (x, px, y, py, ptau).
  auto lin = [&](int row, int var) { return c[(1 + var) * kMixedOutputs + row]; };
  const double B[2][2] = {{lin(1, 1), lin(1, 3)}, {lin(3, 1), lin(3, 3)}};  // d(Px, Py)/d(px, py)
  const double det = B[0][0] * B[1][1] - B[0][1] * B[1][0];
  if (!(std::abs(det) > 0.5)) {  // N's linear part is the identity to round-off: det 1
    std::ostringstream w;
    w << "map mode: tracking.map.form = symplectic: the map of elements " << map.first << ".." << map.last
      << " divided by its linear part has d(Px, Py)/d(px, py) of determinant " << det
      << ", not near 1: no generating function of the second kind about the identity (use tracking.map.form = "
         "taylor)";
    throw InputError(w.str());
  }
  const double Binv[2][2] = {{B[1][1] / det, -B[0][1] / det}, {-B[1][0] / det, B[0][0] / det}};
  // The mixed variables w = (x, Px, y, Py, ptau) as the series' variables.
  Tps w[tpsa::kVars];
  for (int v = 0; v < tpsa::kVars; ++v) w[v] = Tps::variable(v);
  // Partial inversion: the entrance momenta (px, py) as series in w, from
  // (Px, Py) = M_P(x, px, y, py, ptau), by the chord iteration
  // u <- u + B^-1 (P - M_P(x, u, y, ptau)); each pass fixes at least one more order.
  Tps u[2] = {Tps(0.0), Tps(0.0)};
  Tps out[kMixedOutputs];
  for (int it = 0; it < map.order + 6; ++it) {
    const Tps args[tpsa::kVars] = {w[0], u[0], w[2], u[1], w[4]};
    compose(c, kMixedOutputs, kMixedOutputs, n, args, out);
    const Tps r0 = w[1] - out[1], r1 = w[3] - out[3];
    u[0] += Binv[0][0] * r0 + Binv[0][1] * r1;
    u[1] += Binv[1][0] * r0 + Binv[1][1] * r1;
  }
  // The rows at the solution, and how well it solves the exit momenta.
  const Tps args[tpsa::kVars] = {w[0], u[0], w[2], u[1], w[4]};
  compose(c, kMixedOutputs, kMixedOutputs, n, args, out);
  const double residual = std::max(weighted_max(w[1] - out[1]), weighted_max(w[3] - out[3]));
  if (!(residual <= 1e-13 * tpsa::kNormRadius)) {
    std::ostringstream w2;
    w2 << "map mode: tracking.map.form = symplectic: the partial inversion of the map of elements " << map.first << ".."
       << map.last << " does not converge (residual " << residual << ")";
    throw InputError(w2.str());
  }
  // The rows f = (px, X, py, Y, T - tau) in w: the gradient of F2, to the truncation.
  const Tps* f[kMixedOutputs] = {&u[0], &out[0], &u[1], &out[2], &out[4]};
  // Made an exact gradient (Euler's theorem for homogeneous parts): the degree-e part of
  // dF2/dw_j is (f_j,e + sum_i w_i d f_i,e / dw_j) / (e + 1), where
  // F2_(e+1) = sum_i w_i f_i,e / (e + 1). For rows that are a gradient it gives them back.
  GeneratingFunction g;
  g.coef.assign(static_cast<std::size_t>(n) * kMixedOutputs, 0.0);
  auto at = [&](int k, int row) -> double& {
    return g.coef[static_cast<std::size_t>(k) * kMixedOutputs + static_cast<std::size_t>(row)];
  };
  for (int j = 0; j < kMixedOutputs; ++j)
    for (int k = 0; k < n; ++k) at(k, j) += f[j]->coefficient(k) / (t.degree[k] + 1.0);
  for (int i = 0; i < kMixedOutputs; ++i)
    for (int k = 0; k < n; ++k) {
      const double a = f[i]->coefficient(k);
      if (a == 0.0) continue;
      for (int j = 0; j < kMixedOutputs; ++j) {
        const int ej = t.exponent[k][j];
        if (ej == 0) continue;
        int e[tpsa::kVars];
        for (int v = 0; v < tpsa::kVars; ++v) e[v] = t.exponent[k][v];
        --e[j];
        ++e[i];
        at(t.index(e), j) += ej * a / (t.degree[k] + 1.0);
      }
    }
  for (int j = 0; j < kMixedOutputs; ++j)
    for (int k = 0; k < n; ++k)
      g.asymmetry = std::max(g.asymmetry, std::abs(at(k, j) - f[j]->coefficient(k)) * t.norm_weight[k]);
  return g;
}

void chord_inverse(const double* coef, double (&inv)[4]) {
  // px = row 0, py = row 2; Px is variable 1, Py variable 3 (monomials 2 and 4).
  auto lin = [&](int row, int var) { return coef[(1 + var) * kMixedOutputs + row]; };
  const double a = lin(0, 1), b = lin(0, 3), c = lin(2, 1), d = lin(2, 3);
  const double det = a * d - b * c;
  inv[0] = d / det;
  inv[1] = -b / det;
  inv[2] = -c / det;
  inv[3] = a / det;
}
}  // namespace sextant
