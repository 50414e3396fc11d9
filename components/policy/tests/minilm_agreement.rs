//! The distilled table agrees with the live all-MiniLM-L6-v2 model (runs when the model folder
//! exists and the crate is built with `--features minilm`; skipped otherwise, listed at exit, and
//! a failure under `TRIHELPER_REQUIRE_EXTRAS=1`, which `.ci/run` exports).

#[cfg(feature = "minilm")]
mod live {
    use th_policy::scorer::{FrontierScorer, MiniLmScorer, PriorTable};
    use th_types::Category;

    fn model_dir() -> Option<std::path::PathBuf> {
        let d = std::env::var("TH_MINILM_DIR")
            .map(std::path::PathBuf::from)
            .unwrap_or_else(|_| {
                std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/all-minilm-l6-v2")
            });
        d.join("model.safetensors").is_file().then_some(d)
    }

    /// The model folder, when the model is there for `test`.
    fn model_for(test: &str) -> Option<std::path::PathBuf> {
        let d = model_dir();
        th_extras::need(th_extras::TEXT_MODEL, d.is_some(), test)
            .then_some(d)
            .flatten()
    }

    fn argmax(p: &[f32]) -> usize {
        (0..p.len()).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap_or(0)
    }

    /// Spearman rank correlation of two equally long vectors.
    fn spearman(a: &[f32], b: &[f32]) -> f64 {
        let rank = |v: &[f32]| {
            let mut idx: Vec<usize> = (0..v.len()).collect();
            idx.sort_by(|&i, &j| v[i].total_cmp(&v[j]));
            let mut r = vec![0.0; v.len()];
            for (k, &i) in idx.iter().enumerate() {
                r[i] = k as f64;
            }
            r
        };
        let (ra, rb) = (rank(a), rank(b));
        let n = a.len() as f64;
        let d2: f64 = ra.iter().zip(&rb).map(|(x, y)| (x - y).powi(2)).sum();
        1.0 - 6.0 * d2 / (n * (n * n - 1.0))
    }

    /// Multi-object sets for the agreement check (rooms of a house).
    pub fn sets() -> Vec<Vec<Category>> {
        use Category::*;
        vec![
            vec![Sink, Bathtub],
            vec![ChestOfDrawers, Shelf],
            vec![Table, Chair],
            vec![Sofa, TvMonitor, Table],
            vec![Cabinet, Sink],
            vec![Bed, ChestOfDrawers],
            vec![Shelf, Plant],
            vec![Sofa, Plant, Table],
        ]
    }

    #[test]
    fn table_agrees_with_live_model() {
        let Some(dir) = model_for(th_extras::test_name!()) else {
            return;
        };
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../config/prior_table.toml");
        let table = PriorTable::load(path).expect("config/prior_table.toml");
        let mut live = MiniLmScorer::load(&dir, table.temperature).expect("model loads");
        // Single objects: the table is the model's own output.
        for c in Category::ALL {
            let p = live.distribution(&[c]).unwrap();
            let t = table.distribution(&[c]);
            for g in 0..6 {
                assert!((p[g] - t[g]).abs() < 1e-4, "{c:?}: live {p:?} table {t:?}");
            }
        }
        // Object sets: same argmax for most, and rank-correlated scores.
        let mut same = 0;
        let mut rhos = Vec::new();
        for s in sets() {
            let p = live.distribution(&s).unwrap();
            let t = table.distribution(&s);
            same += (argmax(&p) == argmax(&t)) as usize;
            let rho = spearman(&p, &t);
            eprintln!(
                "{s:?}: live argmax {} table argmax {} rho {rho:.2}",
                argmax(&p),
                argmax(&t)
            );
            rhos.push(rho);
        }
        let n = sets().len();
        let mean_rho = rhos.iter().sum::<f64>() / n as f64;
        eprintln!("argmax agreement {same}/{n}, mean Spearman {mean_rho:.2}");
        assert!(same * 4 >= n * 3, "argmax agreement {same}/{n}");
        assert!(mean_rho > 0.6, "mean Spearman {mean_rho}");
    }

    #[test]
    fn live_model_ranks_rooms() {
        let Some(dir) = model_for(th_extras::test_name!()) else {
            return;
        };
        let mut live = MiniLmScorer::load(&dir, 0.05).expect("model loads");
        let bath = live.distribution(&[Category::Sink, Category::Bathtub]).unwrap();
        assert_eq!(argmax(&bath), Category::Toilet.id() as usize, "{bath:?}");
        let bed = live
            .distribution(&[Category::ChestOfDrawers, Category::Shelf])
            .unwrap();
        assert_eq!(argmax(&bed), Category::Bed.id() as usize, "{bed:?}");
        let pt = live
            .score(&[Category::Sink, Category::Bathtub], Category::Toilet)
            .unwrap();
        assert!(pt > 1.0 / 6.0);
    }
}

#[cfg(not(feature = "minilm"))]
#[test]
fn table_agrees_with_live_model() {
    th_extras::need(th_extras::MINILM_FEATURE, false, th_extras::test_name!());
}
