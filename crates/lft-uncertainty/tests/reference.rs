//! Against values from independent tools, committed in `tests/data/lft_reference.json` by
//! `tests/data/make_lft_reference.py` (python-control's `evalfr` for Example 1; numpy for
//! the LFT formulas, the star product, and the Appendix B model read with `tomllib`).

use crate::common;

use faer::{c64, Mat};
use ftc_core::LinearModel;
use lft_uncertainty::{
    lower_lft, star_product, upper_lft, NormBoundedModel, Partitioned, StateSpace,
};
use serde_json::Value;

fn reference() -> Value {
    common::reference("lft_reference.json")
}

fn mat(v: &Value) -> Mat<f64> {
    common::mat_of(v)
}

fn max_abs_diff(a: &Mat<f64>, b: &Mat<f64>) -> f64 {
    assert_eq!((a.nrows(), a.ncols()), (b.nrows(), b.ncols()));
    let mut w = 0.0_f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            w = w.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    w
}

#[test]
fn example_1_matches_python_control_evalfr() {
    let r = &reference()["example1"];
    let g = StateSpace::new(mat(&r["A"]), mat(&r["B"]), mat(&r["C"]), mat(&r["D"])).unwrap();
    let points = r["points"].as_array().unwrap();
    assert_eq!(points.len(), 5);
    for p in points {
        let s = c64::new(p["s"][0].as_f64().unwrap(), p["s"][1].as_f64().unwrap());
        let h = g.transfer_at(s).unwrap();
        let (re, im) = (mat(&p["re"]), mat(&p["im"]));
        let ours_re = Mat::from_fn(2, 2, |i, j| h[(i, j)].re);
        let ours_im = Mat::from_fn(2, 2, |i, j| h[(i, j)].im);
        let scale = 1.0 + re.norm_max().max(im.norm_max());
        assert!(max_abs_diff(&ours_re, &re) < 1e-13 * scale, "s = {s:?}");
        assert!(max_abs_diff(&ours_im, &im) < 1e-13 * scale, "s = {s:?}");
    }
}

#[test]
fn lfts_and_star_product_match_numpy() {
    let r = reference();
    let l = &r["lft"];
    let m = mat(&l["M"]);
    let lower = lower_lft(m.as_ref(), mat(&l["delta_lower"]).as_ref()).unwrap();
    assert!(max_abs_diff(&lower, &mat(&l["lower"])) < 1e-14);
    let upper = upper_lft(m.as_ref(), mat(&l["delta_upper"]).as_ref()).unwrap();
    assert!(max_abs_diff(&upper, &mat(&l["upper"])) < 1e-14);

    let s = &r["star"];
    let split = |v: &Value| {
        (
            v[0].as_u64().unwrap() as usize,
            v[1].as_u64().unwrap() as usize,
        )
    };
    let (pr, pc) = split(&s["P_split"]);
    let (kr, kc) = split(&s["K_split"]);
    let p = Partitioned::new(mat(&s["P"]), pr, pc).unwrap();
    let k = Partitioned::new(mat(&s["K"]), kr, kc).unwrap();
    let pk = star_product(&p, &k).unwrap();
    assert_eq!((pk.rows1(), pk.cols1()), split(&s["PK_split"]));
    assert!(max_abs_diff(&pk.matrix().to_owned(), &mat(&s["PK"])) < 1e-14);
}

#[test]
fn appendix_b_evaluation_matches_numpy() {
    let r = &reference()["appendix_b"];
    let floats = |v: &Value| -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let model = LinearModel::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../configs/models/b747_appendix_b.toml"
    ))
    .unwrap();
    let nb = NormBoundedModel::from_linear_model(&model).unwrap();
    let (a, b) = nb
        .evaluate_scalars(&floats(&r["delta1"]), &floats(&r["delta2"]))
        .unwrap();
    assert!(max_abs_diff(&a, &mat(&r["A"])) < 1e-13);
    assert!(max_abs_diff(&b, &mat(&r["B"])) < 1e-15);
}
