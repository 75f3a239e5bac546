//! Prints `name hash` (RIHS01, as ROS 2 Jazzy computes it) for every type the
//! `.msg` / `.srv` / `.action` files of cpr-msgs define, one line each, sorted by name:
//! messages, services with their `_Request`, `_Response` and `_Event` messages, and
//! actions with every type rosidl derives from them.
//!
//! `cargo run -p cpr-msgs --example type_hashes [TYPE...]`: with type names, only
//! those (an unknown one: one error line, exit code 2).

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "-h" || a == "--help") {
        println!("usage: type_hashes [TYPE...]   (TYPE: pkg/msg/Name, pkg/srv/Name, pkg/action/Name, ...)");
        return ExitCode::SUCCESS;
    }
    let names = if args.is_empty() {
        cpr_msgs::type_hash::type_names()
    } else {
        args
    };
    let mut out = String::new();
    for name in names {
        match cpr_msgs::type_hash::type_hash(&name) {
            Ok(hash) => out.push_str(&format!("{name} {hash}\n")),
            Err(e) => {
                eprintln!("type_hashes: {e}");
                return ExitCode::from(2);
            }
        }
    }
    print!("{out}");
    ExitCode::SUCCESS
}
