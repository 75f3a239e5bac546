//! The URDF files in `urdf/` are what the generator produces now from `params/`, so they cannot
//! drift from the model.

use cpr_description::{params_from_yaml, urdf};
use std::path::Path;

fn check(name: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let params_path = root.join(format!("../../params/{name}.yaml"));
    let text = std::fs::read_to_string(&params_path).unwrap();
    let params = params_from_yaml(&text, &params_path.display().to_string()).unwrap();
    let generated = urdf(&params).unwrap();
    let committed = std::fs::read_to_string(root.join(format!("urdf/{name}.urdf"))).unwrap();
    if generated != committed {
        let (line, (now, then)) = generated
            .lines()
            .zip(committed.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b)
            .unwrap_or((
                generated.lines().count().min(committed.lines().count()),
                ("(end)", "(end)"),
            ));
        panic!(
            "nodes/cpr-description/urdf/{name}.urdf is stale (line {}: generator `{now}`, file `{then}`); \
             regenerate it: cargo run -p cpr-description -- urdf --params params/{name}.yaml > nodes/cpr-description/urdf/{name}.urdf",
            line + 1
        );
    }
}

#[test]
fn committed_prototype_urdf_is_what_the_generator_writes_for_params_prototype_yaml() {
    check("prototype");
}

#[test]
fn committed_guideline_urdf_is_what_the_generator_writes_for_params_guideline_yaml() {
    check("guideline");
}
