// The KKT system of one step of an equality-constrained SQP with a limited-memory Hessian:
//
//     [ B  Jᵀ ] [ a ]   [ r1 ]        B = σ I − W C Wᵀ   (compact L-BFGS, Byrd, Nocedal & Schnabel 1994:
//     [ J  0  ] [ b ] = [ r2 ],       W n × k, C = (C⁻¹)⁻¹ with C⁻¹ k × k given)
//
// J (m × n, m ≤ n, full row rank) has a fixed sparsity pattern (triplets). The σ I part is solved
// through the row-scaled normal matrix S = D J Jᵀ D (D = 1/row norms); the low-rank part by
// Woodbury; iterative refinement against the unfactored system recovers the digits that the squared
// condition number of S costs (S of the benchmark DMS has cond ~1e11: each refinement step gains
// about five digits). One factor serves any σ, so the least-squares multipliers cost no second
// factorization.
//
// S is factored as a block-tridiagonal matrix with dense blocks. The row groups come from J's pattern,
// once: each group holds every row that couples (shares a column) with the group before it, so S has
// no entry beyond the first off-diagonal block. The Cholesky is "twisted": the groups above the middle
// one are eliminated top-down, those below it bottom-up, the middle one last. The two chains are
// independent (a thread each; one sequential sweep would be most of the factorization), and the order is
// the same for any thread count, so are the results. For the time-ordered NLPs (shooting,
// transcription) a group is one node's constraints, so the blocks are small (35 rows on the benchmark)
// and the whole factorization runs in dense kernels: O(m) time and memory. A column with a single
// entry in a group (the −I of a continuity condition) is kept apart: it only adds to S's diagonal.
// Any J works; a J that couples everything gives one dense block.
//
// On shooting NLPs cond(S) grows like N⁴ (1e11 at N = 80, 1e15 at 640: the output constraints of
// consecutive nodes nearly repeat each other), which no factorization of S survives in double beyond
// N ~ 1000. So where S's Cholesky has a pivot below 1e-6 (cond(S) beyond 1e12, where a refinement step
// gains less than four digits), or a solve's refinement on it stalls above a backward error of 1e-10,
// the system is factored instead through an orthogonal factorization of the scaled Jacobian itself,
// (D J)ᵀ = Q [R; 0] (Householder, block by block over the same groups: R is block bidiagonal, twisted
// like the Cholesky factor, Q a product of one block reflector per group). It touches only J, whose
// condition number is the square root of S's, and solves the augmented system backward stably
// (u = Qᵀa: Rᵀ u₁ = D r2, σ u₂ = (Qᵀ r1)₂, R b̃ = (Qᵀ r1)₁ − σ u₁): without refinement to a backward
// error of 1e-13 at N = 80 and 4e-11 at N = 2560, and 3e-16 after one step. Its factorization costs
// about twice the Cholesky's at N = 80, where the Cholesky's solves need one refinement step (the whole
// SQP solve is 7 % slower on the QR alone), so it is the fallback, not the default. Once a factorization or a
// solve needed it, the next factorizations (J changes little between SQP iterations) use it directly.
// Every QR solve takes one refinement step: the QR is backward stable normwise, the step makes it so row
// by row where J's columns differ in scale by orders of magnitude.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#include <Eigen/QR>
#include <cstddef>
#include <limits>
#include <vector>

namespace umdms {

class EqualityKKT {
 public:
  using Index = Eigen::Index;
  using Mat = Eigen::MatrixXd;
  using Vec = Eigen::VectorXd;
  // How factorize() factors: the Cholesky of S with the QR as its fallback (kAutomatic), or either
  // alone. The QR alone is for tests and measurements.
  enum class Factorization { kAutomatic, kCholesky, kQR };

  // rows, cols: the nnz triplet positions of J (duplicates are summed). threads: for the block
  // products of factorize (the results do not depend on it). Throws std::invalid_argument for
  // indices outside m × n, m > n or threads < 1.
  EqualityKKT(Index m, Index n, const std::vector<int>& rows, const std::vector<int>& cols, int threads = 1);

  // Heap bytes of the factor for `groups` row groups of at most `rows` rows, each with at most
  // `dense_columns` dense columns and QR panels of at most `panel_rows` rows: per group D J on its
  // rows and dense columns, the two blocks of BlockFactor, and the QR's panel with its R block to the
  // neighbour. An upper bound a caller can check before J exists (for a time-ordered NLP a group is a
  // node's or a step's constraints, and a panel's rows are the node's variables and what the groups
  // before it leave undetermined: a small NLP of the same model has the sizes of a large one).
  static std::size_t factor_bytes(Index groups, Index rows, Index dense_columns, Index panel_rows);

  Index n_variables() const { return n_; }
  Index n_constraints() const { return m_; }
  Index n_nonzeros() const { return nnz_; }
  // Row group sizes of the block-tridiagonal S, and the most dense columns of a group.
  std::vector<Index> group_sizes() const;
  Index max_dense_columns() const;
  // Rows of each group's panel in the QR (J's columns, i.e. variables): those the groups before it in
  // its chain leave over, and those that first enter there.
  std::vector<Index> panel_rows() const;
  // The smallest pivot of the last factorization (a diagonal entry of the Cholesky factor of S or of
  // R, each a Cholesky factor of S in its own elimination order: 1/pivot² bounds cond(S) from below;
  // 0 where a group had more rows than the variables left to it), and whether it is the QR.
  double min_pivot() const { return min_pivot_; }
  bool orthogonal() const { return orthogonal_; }
  void set_factorization(Factorization f) { mode_ = f; }
  Factorization factorization() const { return mode_; }

  // J's values in triplet order (n_nonzeros()). Returns false, and keeps no factor, when J has a zero row or
  // is numerically rank-deficient: a Cholesky pivot below 1e-8 (cond(S) beyond 1e16) without the QR
  // to fall back on, or an |R_ii| below 1e-12 (cond(J) beyond 1e12, where a step would have no
  // correct digit in its worst-determined direction), or a group with more rows than the variables
  // left to it.
  bool factorize(const double* values);

  // Sets B = σ I − W C Wᵀ for the solves that follow (W may have 0 columns). Requires a factor.
  // Returns false when the Woodbury capacitance matrix is singular.
  bool set_hessian(double sigma, const Mat& W, const Mat& C_inv);

  // Solves the KKT system for the columns of R1 (n × p), R2 (m × p) into A (n × p), Bm (m × p) with up
  // to `refine` refinement steps (fewer once they stop gaining or reach 1e-12; on the QR at least one
  // where refine ≥ 1); returns the backward error
  // ‖r − K x‖∞ / ‖|K||x| + |r|‖∞ of the result per block row, the constraint rows scaled to unit
  // norm: ~1e-16 for a backward-stable solve.
  // Where refinement stalls above 1e-10 on the Cholesky factor and the mode is kAutomatic, J is
  // factored again by the QR (kept for later factorizations, see factorize) and the solve starts over.
  double solve(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm, int refine);

  // λ minimizing ‖g + Jᵀλ‖₂ (the least-squares multiplier estimate), refined up to `refine` times.
  Vec least_squares_multipliers(const Vec& g, int refine) const;

  // J x (m) and Jᵀ y (n) with the current values.
  Vec multiply(const Vec& x) const;
  Vec multiply_transpose(const Vec& y) const;

 private:
  struct Single {  // a column with one entry in its group: it adds to S's diagonal only
    Index row, col;  // local row, global column
    double value;
  };
  struct Group {
    Index row0 = 0, rows = 0;       // rows [row0, row0 + rows) of J
    std::vector<Index> dense_cols;  // global columns with two or more entries in the group
    Mat D;                          // D J on the group's rows and dense columns
    std::vector<Single> singles;
    std::vector<std::pair<int, Index>> to_dense, to_single;  // triplet → offset in D / index in singles
    // columns shared with the next group h, by kind (positions in dense_cols, indices in singles)
    std::vector<Index> dd_g, dd_h;
    std::vector<std::pair<Index, Index>> sd, ds, ss;  // (this, next): single-dense, dense-single, single-single
  };
  struct BlockFactor {   // one group's share of the block Cholesky of S, in place
    // A: S's diagonal block, then (lower triangle) L, the Cholesky factor of its Schur complement.
    // off: S(next, this), then the factor's block that couples the two groups: S(next, this) L_this⁻ᵀ
    // above the middle group, L_next⁻¹ S(next, this) from the middle one on.
    // Two blocks a group, not four: at N = 320 the factor outgrows the L2 cache.
    Mat A, off;
  };
  // One group's share of the QR of (D J)ᵀ. The twist of the Cholesky: groups above a middle one are
  // reduced top-down, each coupling to the next, those below it bottom-up, each coupling to the one
  // before, the middle one last (chosen to balance the two chains' work, see build_panels). A group's panel holds the rows (variables) that a chain's groups
  // before it left over ("carried", in their reflected form) and the variables whose rows enter here
  // ("fresh": first touched by this group above the middle, last touched below it); its R block to the
  // neighbour and the rows it carries on come from reflecting the fresh rows' entries there.
  struct Panel {
    std::vector<Index> fresh;         // global columns of J, ascending
    std::vector<Index> at, at_next;   // where each fresh column lies in this group and in the neighbour:
                                      // a dense column p ≥ 0, a single −1 − i, or kNowhere
    Index rows = 0;                   // carried + fresh (from the pattern: the QR fails where rows < the group's)
    Index carried = 0, carried_below = 0;  // rows carried in (the middle group: from above, from below)
    Index retired = 0, retired_at = 0;     // rows the squeeze of the carry passes to Z2, and where there
    Eigen::HouseholderQR<Mat> qr;     // of the panel [carried; fresh] × the group's rows
    Eigen::HouseholderQR<Mat> squeeze;  // of the rows carried on, where they outnumber the neighbour's rows
    Mat off;                          // R(this group, neighbour)
  };
  static constexpr Index kNowhere = std::numeric_limits<Index>::min();
  // The QR's refusal: an |R_ii| below this (cond(J) beyond 1e12), four decades above an exactly
  // singular J's (~ε).
  static constexpr double kQRFloor = 1e-12;

  template <class F>
  void for_each_group(F&& f) const;
  template <class F>
  void for_each_group_by_parity(F&& f) const;
  Mat scaled_times(const Mat& X) const;             // D J X   (m × p)
  Mat scaled_transpose_times(const Mat& Y) const;   // (D J)ᵀ Y (n × p)
  void solve_normal(Mat& X) const;                  // S⁻¹ X in place, with the Cholesky factor
  void solve_sigma(double sigma, const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const;
  void solve_sigma_qr(double sigma, const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const;
  void solve_low_rank(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm) const;
  double refine_solution(const Mat& R1, const Mat& R2, Mat& A, Mat& Bm, int refine) const;  // returns solve()'s error
  bool woodbury();  // Wa_, Wb_ and the capacitance from W_, C_inv_ with the current factor
  bool upgrade_to_qr();  // J factored again by the QR; false where the mode forbids it or J is singular there
  void apply(double sigma, bool low_rank, const Mat& A, const Mat& Bm, Mat& Y1, Mat& Y2) const;
  // The backward error of solve() for x = (A, Bm), r = (R1, R2), residuals E1, E2 already formed.
  double backward_error(const Mat& R1, const Mat& R2, const Mat& A, const Mat& Bm, const Mat& E1,
                        const Mat& E2) const;

  bool assemble(const double* values);  // D and d of every group; false for a zero row
  bool factor_cholesky(double min_allowed);  // S's blocks and their Cholesky; false below min_allowed
  template <class X>
  void sweep(X& x) const;               // S⁻¹ x in place (a vector or a matrix)
  void build_panels();                  // the panels' fresh columns, from the groups (construction)
  bool factor_qr(double min_allowed);   // the panels' QR; false for |R_ii| below min_allowed
  // Qᵀ R1 over the panels' variables: Z1 (m × p, R's rows) and Z2 (z2_rows_ × p, the rows beyond them).
  void apply_qt(const Mat& R1, Mat& Z1, Mat& Z2) const;
  void apply_q(const Mat& Z1, const Mat& Z2, Mat& A) const;  // A's panel rows = Q [Z1; Z2]
  Eigen::TriangularView<const Eigen::Block<const Mat>, Eigen::Upper> r_block(Index j) const;  // R(j, j)
  void solve_r(Mat& Y) const;           // R⁻¹ Y in place
  void solve_rt(Mat& Y) const;          // R⁻ᵀ Y in place

  Index m_, n_, nnz_;
  int threads_;
  std::vector<Group> groups_;
  std::vector<BlockFactor> factor_;
  std::vector<Panel> panels_;
  Index mid_qr_ = 0;              // the QR's middle group (the Cholesky's is the middle one)
  Index z2_rows_ = 0;             // rows of Qᵀ r1 beyond R's: the squeezes' and the middle panel's
  std::vector<Index> free_cols_;  // columns of J without entries
  Factorization mode_ = Factorization::kAutomatic;
  bool orthogonal_ = false;       // the current factor is the QR
  bool prefer_qr_ = false;        // a solve needed the QR: factorize starts there
  Vec d_;  // row scaling D
  bool factored_ = false;
  double min_pivot_ = 0.0;
  // Hessian of the current solves
  double sigma_ = 1.0;
  Mat W_, C_inv_, Wa_, Wb_;                  // W, C⁻¹ and K0⁻¹ [W; 0]
  Eigen::PartialPivLU<Mat> cap_, c_inv_lu_;  // capacitance C⁻¹ − Wᵀ Wa, and C⁻¹
};

}  // namespace umdms
