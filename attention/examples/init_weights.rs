//! Writes a freshly initialised (untrained) attention model: `init_weights OUT.safetensors [SEED]`.
//! Handy for tests and for starting a training run elsewhere; `dcmrta train` writes trained ones.

fn main() {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .expect("usage: init_weights OUT.safetensors [SEED]");
    let seed = args
        .next()
        .map_or(1, |s| s.parse().expect("SEED: an integer"));
    let cfg = attention::model::AttentionConfig::default();
    let (varmap, _) = attention::model::AttentionModel::init(&cfg, seed).expect("init");
    attention::model::AttentionModel::save(&varmap, &cfg, std::path::Path::new(&out))
        .expect("save");
    println!("wrote {out}");
}
