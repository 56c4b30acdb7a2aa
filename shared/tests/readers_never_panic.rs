//! The readers take files from outside the process: whatever the bytes, they return a problem
//! or an error, never panic. Inputs are built from the formats' own tokens so that the parsers
//! get deep, plus arbitrary text.

use std::path::Path;

use proptest::prelude::*;
use shared::lcp::io::{matrix_market, siconos};

fn token() -> impl Strategy<Value = String> {
    prop_oneof![
        (0usize..6).prop_map(|v| v.to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v}")),
        Just("-1".to_string()),
        Just("18446744073709551615".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("x".to_string()),
        Just("%%MatrixMarket matrix coordinate real general".to_string()),
        Just("%%MatrixMarket matrix coordinate real symmetric".to_string()),
        Just("#".to_string()),
        Just("\n".to_string()),
    ]
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![proptest::collection::vec(token(), 0..60).prop_map(|t| t.join(" ")), ".{0,200}"]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn siconos_never_panics(t in text()) {
        let _ = siconos::parse(&t, Path::new("fuzz.dat"));
    }

    #[test]
    fn siconos_never_panics_on_a_mangled_real_file(cut in 0usize..120, junk in token()) {
        let real = "4\n1\n4\n4\n4\n2\n2\n2 4\n2 4\n3\n4\n0 2 4\n0 1 0 1\n0\n1 0 0 1\n1\n0 0 0 0\n2\n0 0 0 0\n3\n1 0 0 1\n-1 -1 -1 -1\n";
        let cut = cut.min(real.len());
        let t = format!("{}{junk}{}", &real[..cut], &real[cut..]);
        let _ = siconos::parse(&t, Path::new("fuzz.dat"));
    }

    #[test]
    fn matrix_market_never_panics(m in text(), q in text()) {
        let _ = matrix_market::parse(&m, Path::new("fuzz.mtx"), &q, Path::new("q.txt"));
    }
}
