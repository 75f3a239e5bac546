//! `cpr-recorder [--ros-args -p output:=DIR -p include:="[/cpr/**]" ...]`: records the CPR
//! topics to a rosbag2 MCAP bag until SIGINT/SIGTERM (see the crate docs and ARCHITECTURE.md §1).
//! Bad parameters or an output directory that cannot be created: one line, exit 2.
//! A bag that could not be completed (e.g. the disk filled up): exit 1.

use cpr_recorder::recorder::{self, Settings};
use cpr_ros::{exit_bad_input, RosNode};
use rosbag2_mcap::BagWriter;

const PROGRAM: &str = "cpr-recorder";

#[tokio::main(flavor = "current_thread")]
async fn main() {
    let mut node =
        RosNode::start(recorder::node_spec()).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let settings = Settings::from_node(&node).unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
    let bag = if settings.append {
        let (bag, recovered) = BagWriter::append(&settings.output, settings.writer.clone())
            .unwrap_or_else(|e| exit_bad_input(PROGRAM, e));
        if let Some(r) = recovered {
            node.logger().warn(&format!(
                "continuing the bag {} after an earlier recorder: {} file(s) recovered ({} rewritten), {} messages kept; writing {}",
                settings.output.display(),
                r.files.len(),
                r.rewritten(),
                r.message_count,
                bag.files().last().map(|f| f.display().to_string()).unwrap_or_default()
            ));
        }
        bag
    } else {
        BagWriter::create(&settings.output, settings.writer.clone())
            .unwrap_or_else(|e| exit_bad_input(PROGRAM, e))
    };
    let local = tokio::task::LocalSet::new();
    let code = local
        .run_until(recorder::run(&mut node, settings, bag))
        .await;
    drop(local);
    node.shutdown();
    std::process::exit(code);
}
