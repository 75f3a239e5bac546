//! Logging macros that give /rosout records their whole call site: `file`, `line` and
//! `function` (rclcpp's `RCLCPP_INFO` records `__FILE__`, `__LINE__` and `__func__`).
//!
//! ```text
//! cpr_ros::log_info!(logger, "rate now {rate} /min");   // function: my_node::run
//! ```

/// The path of a function's item name as `std::any::type_name` gives it
/// (`crate::module::function::here`), without the helper's own name and without the
/// `{{closure}}` segments of closures and async blocks: `crate::module::function`.
pub fn function_path(type_name_of_helper: &'static str) -> &'static str {
    let mut path = type_name_of_helper
        .strip_suffix("::here")
        .unwrap_or(type_name_of_helper);
    while let Some(outer) = path.strip_suffix("::{{closure}}") {
        path = outer;
    }
    path
}

/// The path of the enclosing function, e.g. `cpr_controller::run`.
#[macro_export]
macro_rules! function_name {
    () => {{
        fn here() {}
        $crate::log_macros::function_path(::std::any::type_name_of_val(&here))
    }};
}

/// Logs a formatted line at `severity` with file, line and the enclosing function.
#[macro_export]
macro_rules! log_at_site {
    ($logger:expr, $severity:expr, $($arg:tt)+) => {
        $logger.log_at(
            $severity,
            &::std::format!($($arg)+),
            ::std::file!(),
            $crate::function_name!(),
            ::std::line!(),
        )
    };
}

/// `log_debug!(logger, "format {}", args)`: as [`Logger::debug`], with the function name.
#[macro_export]
macro_rules! log_debug {
    ($logger:expr, $($arg:tt)+) => { $crate::log_at_site!($logger, $crate::Severity::Debug, $($arg)+) };
}

/// `log_info!(logger, "format {}", args)`: as [`Logger::info`], with the function name.
#[macro_export]
macro_rules! log_info {
    ($logger:expr, $($arg:tt)+) => { $crate::log_at_site!($logger, $crate::Severity::Info, $($arg)+) };
}

/// `log_warn!(logger, "format {}", args)`: as [`Logger::warn`], with the function name.
#[macro_export]
macro_rules! log_warn {
    ($logger:expr, $($arg:tt)+) => { $crate::log_at_site!($logger, $crate::Severity::Warn, $($arg)+) };
}

/// `log_error!(logger, "format {}", args)`: as [`Logger::error`], with the function name.
#[macro_export]
macro_rules! log_error {
    ($logger:expr, $($arg:tt)+) => { $crate::log_at_site!($logger, $crate::Severity::Error, $($arg)+) };
}

#[cfg(test)]
mod tests {
    use super::function_path;

    #[test]
    fn function_paths_lose_the_helper_and_closure_segments() {
        assert_eq!(function_path("node::run::here"), "node::run");
        assert_eq!(
            function_path("node::run::{{closure}}::{{closure}}::here"),
            "node::run"
        );
        assert_eq!(function_path("plain"), "plain");
    }

    #[test]
    fn function_name_is_the_enclosing_function() {
        assert_eq!(
            crate::function_name!(),
            "cpr_ros::log_macros::tests::function_name_is_the_enclosing_function"
        );
        let in_closure = || crate::function_name!();
        assert_eq!(
            in_closure(),
            "cpr_ros::log_macros::tests::function_name_is_the_enclosing_function"
        );
        struct Loop;
        impl Loop {
            fn step(&self) -> &'static str {
                crate::function_name!()
            }
        }
        assert_eq!(
            Loop.step(),
            "cpr_ros::log_macros::tests::function_name_is_the_enclosing_function::Loop::step"
        );
    }
}
