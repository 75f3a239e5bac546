//! `cpr-play BAG [--rate R] [--loop] [--topic PATTERN]... [--delay S] [--clock [HZ]]
//! [--ros-args ...]`: republishes a bag onto DDS at the recorded timing, with the bag's time
//! on /clock if asked (`cpr_recorder::play`). `cpr-bag play` runs this program, so that the
//! offline tool links no DDS. Prints one JSON line with what was published; bad input
//! (arguments, not a bag, no DDS): one line on stderr, exit 2.

use cpr_recorder::play::{parse_args, run_play, Invocation};
use std::process::ExitCode;

const PROGRAM: &str = "cpr-play";

fn main() -> ExitCode {
    let options = match parse_args(std::env::args().collect()) {
        Ok(Invocation::Play(options)) => options,
        Ok(Invocation::Help(text)) => {
            print!("{text}");
            return ExitCode::SUCCESS;
        }
        Err(line) => {
            eprintln!("{PROGRAM}: {line} (see {PROGRAM} --help)");
            return ExitCode::from(cpr_ros::EXIT_BAD_INPUT as u8);
        }
    };
    match run_play(options) {
        Ok(report) => {
            println!("{}", report.to_json());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{PROGRAM}: {e}");
            ExitCode::from(cpr_ros::EXIT_BAD_INPUT as u8)
        }
    }
}
