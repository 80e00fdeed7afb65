//! Black-box identification of a norm-bounded model from linearizations (Section 2.3.1):
//! entrywise bounds, centre and slope (2.14), the affine model (2.15), and its
//! factorization `A_p = A0 + E1 Δ F1` with one δ per uncertain entry (Example 2), or per
//! group of entries that the data show to vary together.

use crate::error::{shape_mismatch, LftError};
use crate::linalg::max_abs_diff;
use crate::norm_bounded::NormBoundedModel;
use crate::structure::{Block, DeltaStructure};
use faer::{Mat, MatRef};
use ftc_core::matrix::{expect_finite, MatrixError};

/// The largest entry magnitude identified: the fit squares deviations of the entries, which
/// overflows `f64` beyond `sqrt(f64::MAX)`, about 1.3e154.
pub const MAX_ENTRY_MAGNITUDE: f64 = 1e150;

/// The first entry (row, column, value) of `x` beyond `limit` in magnitude.
fn beyond(x: MatRef<'_, f64>, limit: f64) -> Option<(usize, usize, f64)> {
    (0..x.ncols())
        .flat_map(|j| (0..x.nrows()).map(move |i| (i, j)))
        .map(|(i, j)| (i, j, x[(i, j)]))
        .find(|(_, _, v)| v.abs() > limit)
}

/// Which entries may share one δ.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Grouping {
    /// One δ per uncertain entry (Example 2; the default).
    #[default]
    PerEntry,
    /// Entries of one column of A (or of B) that vary together share a δ; each group is a
    /// rank-one term `E_col δ e_k'`.
    Column,
    /// Entries of one row that vary together share a δ (a rank-one term `e_j δ F_row`).
    Row,
    /// Any entries of one matrix that vary together share a δ; a group spread over `r`
    /// distinct columns (or rows, whichever is fewer) becomes a repeated scalar `δ I_r`.
    Any,
}

/// Options of [`identify`].
///
/// - An entry is **certain** (no δ) when its slope `(max - min)/2` is at most
///   `certainty_absolute + certainty_relative * |centre|`. With both at 0 (the default)
///   only entries equal in every model are certain. A certain entry is reproduced within
///   its slope, which the [`IdentifyVerification`] reports.
/// - **Grouping criterion.** Every uncertain entry `e` has, for each input model `i`, the
///   normalized deviation `d_i(e) = (a_i(e) - centre(e)) / slope(e)`, in `[-1, 1]` by
///   construction. Two entries in the scope allowed by `grouping` share one δ when
///   `max_i |d_i(e) - σ d_i(e')| <= group_tolerance` for a sign `σ = ±1`: then the single
///   `δ_i = d_i` moves both entries to their values in model `i`, and the second entry's
///   slope carries the sign `σ`. Groups are formed greedily in column-major order against
///   the first entry of each group, and `δ_i` is the mean of the members' signed
///   deviations, so each input model is reproduced within `2 group_tolerance` times each
///   slope (exactly, up to rounding, with the default `1e-9`). Note that with only two
///   input models every pair of uncertain entries varies together (each model is one end
///   of every interval), so grouping then collapses each scope to one δ, and that is what
///   the data support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdentifyOptions {
    /// Absolute part of the certainty tolerance (units of the entries).
    pub certainty_absolute: f64,
    /// Relative part of the certainty tolerance (times `|centre|`).
    pub certainty_relative: f64,
    /// Which entries may share one δ (the scope of the grouping criterion above).
    pub grouping: Grouping,
    /// Largest `max_i |d_i(e) - σ d_i(e')|` at which two entries share one δ.
    pub group_tolerance: f64,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        Self {
            certainty_absolute: 0.0,
            certainty_relative: 0.0,
            grouping: Grouping::PerEntry,
            group_tolerance: 1e-9,
        }
    }
}

/// The matrix a parameter lives in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Matrix {
    /// The state matrix: the parameter is a scalar block of Δ1 in `A = A0 + E1 Δ1 F1`.
    A,
    /// The input matrix: the parameter is a scalar block of Δ2 in `B = B0 + E2 Δ2 F2`.
    B,
}

/// One entry moved by a δ: `a(row, col) = centre + slope δ`. Indices are 0-based.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterEntry {
    /// 0-based row of the entry.
    pub row: usize,
    /// 0-based column of the entry.
    pub col: usize,
    /// `(max - min)/2`, negative for a grouped entry that moves against its group's first.
    pub slope: f64,
}

/// One uncertain parameter δ (one scalar block of Δ1 or Δ2) and the entries it moves.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Whether the parameter moves entries of A or of B.
    pub matrix: Matrix,
    /// The entries it moves, each with its slope; the first is the group's reference entry.
    pub entries: Vec<ParameterEntry>,
    /// Size of its block `δ I_r` in Δ (1 unless [`Grouping::Any`] joined several rows and
    /// columns).
    pub block_size: usize,
}

impl Parameter {
    /// Its term of the affine model (2.15): the `rows x cols` matrix `A_pi` (or `B_pi`)
    /// with `slope` at each entry it moves.
    pub fn term(&self, rows: usize, cols: usize) -> Mat<f64> {
        let mut t = Mat::zeros(rows, cols);
        for e in &self.entries {
            t[(e.row, e.col)] = e.slope;
        }
        t
    }
}

/// The δ values that reproduce one model, and how well they do.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedDeltas {
    /// One value per parameter of A (per scalar block of Δ1), in `[-1, 1]`.
    pub delta1: Vec<f64>,
    /// One value per parameter of B (per scalar block of Δ2), in `[-1, 1]`.
    pub delta2: Vec<f64>,
    /// `max |A - (A0 + E1 Δ1 F1)|` over the entries, computed from the matrices.
    pub error_a: f64,
    /// `max |B - (B0 + E2 Δ2 F2)|`.
    pub error_b: f64,
}

/// How well the identified model reproduces its inputs.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentifyVerification {
    /// Largest `|A_i - (A0 + E1 Δ1_i F1)|` over all input models and entries.
    pub max_error_a: f64,
    /// Largest `|B_i - (B0 + E2 Δ2_i F2)|`.
    pub max_error_b: f64,
    /// Largest `|δ|` used (at most 1).
    pub max_abs_delta: f64,
    /// Largest entry of the inputs in magnitude, the scale of the errors above.
    pub scale: f64,
}

/// The result of [`identify`]: the envelope (2.14), the affine model (2.15), the
/// factorization, and the δ of every input model.
#[derive(Debug, Clone, PartialEq)]
pub struct Identification {
    /// Entrywise minimum of the input A matrices (`n x n`): the lower end of each interval.
    pub a_min: Mat<f64>,
    /// Entrywise maximum of the input A matrices (`n x n`): the upper end of each interval.
    pub a_max: Mat<f64>,
    /// Entrywise minimum of the input B matrices (`n x m`).
    pub b_min: Mat<f64>,
    /// Entrywise maximum of the input B matrices (`n x m`).
    pub b_max: Mat<f64>,
    /// Entrywise `(max - min)/2` of A, before the certainty tolerance.
    pub a_slope: Mat<f64>,
    /// Entrywise `(max - min)/2` of B, before the certainty tolerance.
    pub b_slope: Mat<f64>,
    /// Parameters of A (Δ1's blocks, in order), then of B (Δ2's blocks).
    pub parameters: Vec<Parameter>,
    /// `A0 = (A_min + A_max)/2`, `E1`, `F1`, `Δ1`, and the same for B.
    pub model: NormBoundedModel,
    /// The δ that reproduce input model `i`, in input order.
    pub input_deltas: Vec<FittedDeltas>,
    /// The check of every input model against the identified model (errors and `|δ|`).
    pub verification: IdentifyVerification,
}

struct Uncertain {
    row: usize,
    col: usize,
    slope: f64,
    deviations: Vec<f64>,
}

/// Identifies a norm-bounded model from models `(A_i, B_i)`; `B_i` may have 0 columns.
///
/// ```
/// use faer::mat;
/// use lft_uncertainty::{identify, IdentifyOptions};
/// // Example 2 of the thesis (B has no columns there).
/// let b = faer::Mat::zeros(2, 0);
/// let models = vec![
///     (mat![[1.0, 2.0], [0.1, -0.2]], b.clone()),
///     (mat![[-0.1, 2.0], [0.9, 3.0]], b.clone()),
///     (mat![[1.1, 2.0], [0.5, 2.0]], b.clone()),
/// ];
/// let id = identify(&models, &IdentifyOptions::default()).unwrap();
/// assert_eq!(id.model.a0()[(1, 1)], 1.4);
/// assert_eq!(id.parameters.len(), 3); // δ1 on (1,1), δ2 on (2,1), δ3 on (2,2)
/// assert!(id.verification.max_error_a < 1e-15);
/// ```
pub fn identify(
    models: &[(Mat<f64>, Mat<f64>)],
    options: &IdentifyOptions,
) -> Result<Identification, LftError> {
    check_options(options)?;
    let Some((a1, b1)) = models.first() else {
        return Err(LftError::Empty {
            what: "models to identify from",
        });
    };
    let n = a1.nrows();
    let m = b1.ncols();
    for (i, (a, b)) in models.iter().enumerate() {
        if a.nrows() != a.ncols() {
            return Err(MatrixError::Shape {
                name: format!("A of model {}", i + 1),
                rows: a.nrows(),
                cols: a.ncols(),
                expected_rows: a.nrows(),
                expected_cols: a.nrows(),
                why: ": a state matrix is square".into(),
            }
            .into());
        }
        if a.nrows() != n || a.ncols() != n {
            return Err(shape_mismatch(
                &format!("A of model {}", i + 1),
                (a.nrows(), a.ncols()),
                "A of model 1",
                (a1.nrows(), a1.ncols()),
                "every model has a square A of one size",
            ));
        }
        if b.nrows() != n || b.ncols() != m {
            return Err(shape_mismatch(
                &format!("B of model {}", i + 1),
                (b.nrows(), b.ncols()),
                "B of model 1",
                (b1.nrows(), m),
                "every model has a B of one shape, one row per state",
            ));
        }
        expect_finite(&format!("A of model {}", i + 1), a.as_ref())?;
        expect_finite(&format!("B of model {}", i + 1), b.as_ref())?;
        for (name, x) in [("A", a), ("B", b)] {
            if let Some((row, col, value)) = beyond(x.as_ref(), MAX_ENTRY_MAGNITUDE) {
                return Err(LftError::EntryTooLarge {
                    matrix: format!("{name} of model {}", i + 1),
                    row: row + 1,
                    col: col + 1,
                    value,
                    limit: MAX_ENTRY_MAGNITUDE,
                });
            }
        }
    }
    if n == 0 {
        return Err(LftError::Empty {
            what: "states (A is 0x0)",
        });
    }

    let a_list: Vec<MatRef<'_, f64>> = models.iter().map(|(a, _)| a.as_ref()).collect();
    let b_list: Vec<MatRef<'_, f64>> = models.iter().map(|(_, b)| b.as_ref()).collect();
    let a_part = identify_matrix(&a_list, n, n, options, Matrix::A);
    let b_part = identify_matrix(&b_list, n, m, options, Matrix::B);

    let model = NormBoundedModel::new(
        a_part.centre.clone(),
        b_part.centre.clone(),
        a_part.e.clone(),
        a_part.f.clone(),
        a_part.structure.clone(),
        b_part.e.clone(),
        b_part.f.clone(),
        b_part.structure.clone(),
    )?;

    let mut input_deltas = Vec::with_capacity(models.len());
    for i in 0..models.len() {
        let delta1 = a_part.group_deltas.iter().map(|d| d[i]).collect();
        let delta2 = b_part.group_deltas.iter().map(|d| d[i]).collect();
        input_deltas.push(reproduce(
            &model,
            &models[i].0,
            &models[i].1,
            delta1,
            delta2,
        )?);
    }
    let scale = models
        .iter()
        .map(|(a, b)| {
            ftc_core::matrix::max_abs(a.as_ref()).max(ftc_core::matrix::max_abs(b.as_ref()))
        })
        .fold(0.0_f64, f64::max);
    let verification = IdentifyVerification {
        max_error_a: input_deltas.iter().map(|d| d.error_a).fold(0.0, f64::max),
        max_error_b: input_deltas.iter().map(|d| d.error_b).fold(0.0, f64::max),
        max_abs_delta: input_deltas
            .iter()
            .flat_map(|d| d.delta1.iter().chain(&d.delta2))
            .fold(0.0_f64, |w, d| w.max(d.abs())),
        scale,
    };
    let mut parameters = a_part.parameters;
    parameters.extend(b_part.parameters);
    Ok(Identification {
        a_min: a_part.min,
        a_max: a_part.max,
        b_min: b_part.min,
        b_max: b_part.max,
        a_slope: a_part.slope,
        b_slope: b_part.slope,
        parameters,
        model,
        input_deltas,
        verification,
    })
}

impl Identification {
    /// The parameters of one matrix, in order: those of A are the blocks of Δ1, those of B
    /// the blocks of Δ2.
    pub fn parameters_of(&self, matrix: Matrix) -> impl Iterator<Item = &Parameter> {
        self.parameters.iter().filter(move |p| p.matrix == matrix)
    }

    /// The δ (clamped to `[-1, 1]`) that bring the identified model closest to `(A, B)`
    /// in the least-squares sense, parameter by parameter (their entries are disjoint),
    /// with the remaining error. For an input model this gives its δ again.
    pub fn fit_deltas(
        &self,
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
    ) -> Result<FittedDeltas, LftError> {
        let (n, m) = (self.model.n_states(), self.model.n_inputs());
        if a.nrows() != n || a.ncols() != n || b.nrows() != n || b.ncols() != m {
            return Err(shape_mismatch(
                "[A B] to fit",
                (a.nrows(), a.ncols() + b.ncols()),
                "[A0 B0]",
                (n, n + m),
                "the model must have the identified shape",
            ));
        }
        let fit = |matrix: Matrix, x: MatRef<'_, f64>, centre: MatRef<'_, f64>| -> Vec<f64> {
            self.parameters_of(matrix)
                .map(|p| {
                    let (num, den) = p.entries.iter().fold((0.0, 0.0), |(num, den), e| {
                        let dev = x[(e.row, e.col)] - centre[(e.row, e.col)];
                        (num + e.slope * dev, den + e.slope * e.slope)
                    });
                    if den > 0.0 {
                        (num / den).clamp(-1.0, 1.0)
                    } else {
                        0.0
                    }
                })
                .collect()
        };
        let delta1 = fit(Matrix::A, a, self.model.a0());
        let delta2 = fit(Matrix::B, b, self.model.b0());
        reproduce(&self.model, &a.to_owned(), &b.to_owned(), delta1, delta2)
    }

    /// Largest amount by which an entry of `(A, B)` lies outside `[min, max]` of the
    /// inputs (0 inside the box).
    pub fn box_excess(&self, a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Result<f64, LftError> {
        // The bounds themselves give the shape (the fields are public).
        let (n, m) = (self.a_min.nrows(), self.b_min.ncols());
        let bounds_agree = self.a_min.ncols() == n
            && self.a_max.nrows() == n
            && self.a_max.ncols() == n
            && self.b_min.nrows() == n
            && self.b_max.nrows() == n
            && self.b_max.ncols() == m;
        if !bounds_agree || a.nrows() != n || a.ncols() != n || b.nrows() != n || b.ncols() != m {
            return Err(shape_mismatch(
                "[A B]",
                (a.nrows(), a.ncols() + b.ncols()),
                "[A0 B0]",
                (n, n + m),
                "the model must have the identified shape",
            ));
        }
        let excess = |x: MatRef<'_, f64>, lo: &Mat<f64>, hi: &Mat<f64>| {
            let mut w = 0.0_f64;
            for j in 0..x.ncols() {
                for i in 0..x.nrows() {
                    w = w.max(lo[(i, j)] - x[(i, j)]).max(x[(i, j)] - hi[(i, j)]);
                }
            }
            w
        };
        Ok(excess(a, &self.a_min, &self.a_max).max(excess(b, &self.b_min, &self.b_max)))
    }
}

fn check_options(o: &IdentifyOptions) -> Result<(), LftError> {
    for (name, value) in [
        ("certainty_absolute", o.certainty_absolute),
        ("certainty_relative", o.certainty_relative),
        ("group_tolerance", o.group_tolerance),
    ] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(LftError::InvalidOption {
                name,
                value,
                why: "it must be finite and >= 0",
            });
        }
    }
    Ok(())
}

fn reproduce(
    model: &NormBoundedModel,
    a: &Mat<f64>,
    b: &Mat<f64>,
    delta1: Vec<f64>,
    delta2: Vec<f64>,
) -> Result<FittedDeltas, LftError> {
    let (a_fit, b_fit) = model.evaluate_scalars(&delta1, &delta2)?;
    Ok(FittedDeltas {
        error_a: max_abs_diff(a.as_ref(), a_fit.as_ref()),
        error_b: max_abs_diff(b.as_ref(), b_fit.as_ref()),
        delta1,
        delta2,
    })
}

struct MatrixPart {
    min: Mat<f64>,
    max: Mat<f64>,
    slope: Mat<f64>,
    centre: Mat<f64>,
    parameters: Vec<Parameter>,
    /// Per parameter, the δ of each input model.
    group_deltas: Vec<Vec<f64>>,
    e: Mat<f64>,
    f: Mat<f64>,
    structure: DeltaStructure,
}

fn identify_matrix(
    list: &[MatRef<'_, f64>],
    rows: usize,
    cols: usize,
    options: &IdentifyOptions,
    matrix: Matrix,
) -> MatrixPart {
    let mut min = list[0].to_owned();
    let mut max = list[0].to_owned();
    for x in &list[1..] {
        for j in 0..cols {
            for i in 0..rows {
                min[(i, j)] = min[(i, j)].min(x[(i, j)]);
                max[(i, j)] = max[(i, j)].max(x[(i, j)]);
            }
        }
    }
    // Halves first: the same numbers (scaling by 2 is exact), without overflow near f64::MAX.
    let centre = Mat::from_fn(rows, cols, |i, j| 0.5 * min[(i, j)] + 0.5 * max[(i, j)]);
    let slope = Mat::from_fn(rows, cols, |i, j| 0.5 * max[(i, j)] - 0.5 * min[(i, j)]);

    // Uncertain entries in column-major order (Example 2 numbers its δ this way).
    let mut uncertain = Vec::new();
    for j in 0..cols {
        for i in 0..rows {
            let s = slope[(i, j)];
            let threshold =
                options.certainty_absolute + options.certainty_relative * centre[(i, j)].abs();
            if s > threshold && s > 0.0 {
                let deviations = list
                    .iter()
                    .map(|x| {
                        // The models at the ends of the interval get exactly -1 and +1.
                        let v = x[(i, j)];
                        if v == min[(i, j)] {
                            -1.0
                        } else if v == max[(i, j)] {
                            1.0
                        } else {
                            ((v - centre[(i, j)]) / s).clamp(-1.0, 1.0)
                        }
                    })
                    .collect();
                uncertain.push(Uncertain {
                    row: i,
                    col: j,
                    slope: s,
                    deviations,
                });
            }
        }
    }

    // Greedy grouping against each group's first entry.
    struct Group {
        members: Vec<(usize, f64)>, // (index into uncertain, sign)
    }
    let same_scope = |a: &Uncertain, b: &Uncertain| match options.grouping {
        Grouping::PerEntry => false,
        Grouping::Column => a.col == b.col,
        Grouping::Row => a.row == b.row,
        Grouping::Any => true,
    };
    let mut groups: Vec<Group> = Vec::new();
    for (k, e) in uncertain.iter().enumerate() {
        let mut placed = false;
        for g in groups.iter_mut() {
            let first = &uncertain[g.members[0].0];
            if !same_scope(first, e) {
                continue;
            }
            for sign in [1.0, -1.0] {
                let gap = first
                    .deviations
                    .iter()
                    .zip(&e.deviations)
                    .map(|(d0, d)| (d - sign * d0).abs())
                    .fold(0.0_f64, f64::max);
                if gap <= options.group_tolerance {
                    g.members.push((k, sign));
                    placed = true;
                    break;
                }
            }
            if placed {
                break;
            }
        }
        if !placed {
            groups.push(Group {
                members: vec![(k, 1.0)],
            });
        }
    }

    let n_models = list.len();
    let mut parameters = Vec::with_capacity(groups.len());
    let mut group_deltas = Vec::with_capacity(groups.len());
    let mut e_cols: Vec<Vec<f64>> = Vec::new(); // columns of E (length rows)
    let mut f_rows: Vec<Vec<f64>> = Vec::new(); // rows of F (length cols)
    let mut blocks = Vec::with_capacity(groups.len());
    for g in &groups {
        let entries: Vec<ParameterEntry> = g
            .members
            .iter()
            .map(|&(k, sign)| ParameterEntry {
                row: uncertain[k].row,
                col: uncertain[k].col,
                slope: sign * uncertain[k].slope,
            })
            .collect();
        let deltas: Vec<f64> = (0..n_models)
            .map(|i| {
                let mean = g
                    .members
                    .iter()
                    .map(|&(k, sign)| sign * uncertain[k].deviations[i])
                    .sum::<f64>()
                    / g.members.len() as f64;
                mean.clamp(-1.0, 1.0)
            })
            .collect();
        let mut distinct_cols: Vec<usize> = entries.iter().map(|e| e.col).collect();
        distinct_cols.sort_unstable();
        distinct_cols.dedup();
        let mut distinct_rows: Vec<usize> = entries.iter().map(|e| e.row).collect();
        distinct_rows.sort_unstable();
        distinct_rows.dedup();
        // A term with entries on r distinct columns is Σ_c E_c e_c' : r rank-one pieces
        // sharing δ, i.e. a block δ I_r (and likewise by rows); take the smaller.
        let block_size = if distinct_cols.len() <= distinct_rows.len() {
            for &c in &distinct_cols {
                let mut col = vec![0.0; rows];
                for e in entries.iter().filter(|e| e.col == c) {
                    col[e.row] = e.slope;
                }
                e_cols.push(col);
                let mut row = vec![0.0; cols];
                row[c] = 1.0;
                f_rows.push(row);
            }
            distinct_cols.len()
        } else {
            for &r in &distinct_rows {
                let mut col = vec![0.0; rows];
                col[r] = 1.0;
                e_cols.push(col);
                let mut row = vec![0.0; cols];
                for e in entries.iter().filter(|e| e.row == r) {
                    row[e.col] = e.slope;
                }
                f_rows.push(row);
            }
            distinct_rows.len()
        };
        blocks.push(Block::Scalar { size: block_size });
        parameters.push(Parameter {
            matrix,
            entries,
            block_size,
        });
        group_deltas.push(deltas);
    }
    let k = e_cols.len();
    let e = Mat::from_fn(rows, k, |i, p| e_cols[p][i]);
    let f = Mat::from_fn(k, cols, |p, j| f_rows[p][j]);
    // Block sizes are at least 1 by construction.
    let structure = DeltaStructure::new(blocks).unwrap_or_default();
    MatrixPart {
        min,
        max,
        slope,
        centre,
        parameters,
        group_deltas,
        e,
        f,
        structure,
    }
}
