//! The six ROS 2 parameter services (`rcl_interfaces`: `get_parameters`,
//! `get_parameter_types`, `set_parameters`, `set_parameters_atomically`, `list_parameters`,
//! `describe_parameters`), served from the node's [`ParameterStore`] as `ros2 param`
//! and rqt expect them.
//!
//! ros2-client 0.12 serves these services itself only from values: its descriptors carry no
//! description, range or read-only flag (`ros2 param describe` would show "(description
//! missing, not implemented)"). The node therefore turns ros2-client's services off and
//! serves them here, with ros2-client's `rcl_interfaces` wire types and its server
//! (RPC-over-DDS "enhanced" mapping, as rmw_fastrtps and every other service of the node).
//!
//! Behaviour, as rclcpp's parameter service:
//! - `describe_parameters`: the declared descriptor (type, description, constraints,
//!   read-only, float or integer range with step); an undeclared name gets a descriptor of
//!   type `NOT_SET`.
//! - `get_parameters` / `get_parameter_types`: `NOT_SET` for an undeclared name.
//! - `set_parameters`: each assignment on its own, one result with the reason per
//!   assignment; `set_parameters_atomically`: all or none.
//! - Every accepted assignment is published as a `rcl_interfaces/msg/ParameterEvent` on
//!   `/parameter_events`, and each one that changed the stored value is handed to the node
//!   ([`crate::RosNode::take_parameter_changes`]) with the value as stored (an integer given
//!   for a double parameter arrives as the double).
//!
//! The request handlers are pure functions of the store (tested below); [`serve`] is the
//! loop that runs them on the DDS servers.

use crate::node::ParameterChange;
use crate::params_bridge::{to_cpr_value, to_ros_value};
use cpr_params::{ParamValue, ParameterDeclaration, ParameterDescriptor, ParameterStore};
use futures::StreamExt;
use ros2_client::parameters::raw;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, ListParametersResult, SetParametersAtomicallyResponse,
    SetParametersRequest, SetParametersResponse,
};
use ros2_client::{Name, Node, Publisher, QosProfile, Server, ServiceMapping, ServiceTypeName};
use std::sync::{Arc, Mutex};
use tokio::sync::mpsc;

/// The parameter every ROS 2 node has: true, node time and stamps follow `/clock`
/// ([`crate::clock`]). Set at start (read-only at run time: the clock a node's cores run on
/// does not change under them).
pub fn use_sim_time_declaration() -> ParameterDeclaration {
    ParameterDeclaration::new("use_sim_time", false)
        .description(
            "node time and stamps follow /clock (rosgraph_msgs/Clock), 0 until the first; \
             loops keep their rate in wall time",
        )
        .read_only()
}

/// A `rcl_interfaces/msg/ParameterValue` on the wire.
pub fn wire_value(value: &ParamValue) -> raw::ParameterValue {
    raw::ParameterValue::from(to_ros_value(value))
}

/// The `NOT_SET` value.
fn not_set() -> raw::ParameterValue {
    raw::ParameterValue::from(ros2_client::ParameterValue::NotSet)
}

/// A descriptor on the wire (`rcl_interfaces/msg/ParameterDescriptor`).
pub fn wire_descriptor(d: &ParameterDescriptor) -> raw::ParameterDescriptor {
    raw::ParameterDescriptor {
        name: d.name.clone(),
        r#type: d.type_.id(),
        description: d.description.clone(),
        additional_constraints: d.additional_constraints.clone(),
        read_only: d.read_only,
        dynamic_typing: d.dynamic_typing,
        floating_point_range: d
            .floating_point_range
            .iter()
            .map(|r| raw::FloatingPointRange {
                from_value: r.from,
                to_value: r.to,
                step: r.step,
            })
            .collect(),
        integer_range: d
            .integer_range
            .iter()
            .map(|r| raw::IntegerRange {
                from_value: r.from,
                to_value: r.to,
                step: i64::try_from(r.step).unwrap_or(i64::MAX),
            })
            .collect(),
    }
}

fn names(list: &[String]) -> Vec<&str> {
    list.iter().map(String::as_str).collect()
}

/// `describe_parameters`.
pub fn describe(
    store: &ParameterStore,
    req: &DescribeParametersRequest,
) -> DescribeParametersResponse {
    DescribeParametersResponse {
        values: store
            .describe(&names(&req.names))
            .iter()
            .map(wire_descriptor)
            .collect(),
    }
}

/// `get_parameters`.
pub fn get(store: &ParameterStore, req: &GetParametersRequest) -> GetParametersResponse {
    GetParametersResponse {
        values: req
            .names
            .iter()
            .map(|n| store.get(n).map_or_else(not_set, wire_value))
            .collect(),
    }
}

/// `get_parameter_types`.
pub fn types(store: &ParameterStore, req: &GetParameterTypesRequest) -> GetParameterTypesResponse {
    GetParameterTypesResponse {
        values: store
            .types(&names(&req.names))
            .into_iter()
            .map(|t| t.id())
            .collect(),
    }
}

/// `list_parameters`.
pub fn list(store: &ParameterStore, req: &ListParametersRequest) -> ListParametersResponse {
    let found = store.list(&names(&req.prefixes), req.depth);
    ListParametersResponse {
        result: ListParametersResult {
            names: found.names,
            prefixes: found.prefixes,
        },
    }
}

/// The assignments of a set request, or why one of them cannot even be read.
fn assignments(req: &SetParametersRequest) -> Vec<Result<(String, ParamValue), String>> {
    req.parameter
        .iter()
        .map(|p| {
            let value = ros2_client::ParameterValue::from(p.value.clone());
            match to_cpr_value(&value) {
                Some(v) => Ok((p.name.clone(), v)),
                None if value == ros2_client::ParameterValue::NotSet => Err(format!(
                    "parameter '{}': a declared parameter cannot be unset",
                    p.name
                )),
                None => Err(format!("parameter '{}': unsupported value type", p.name)),
            }
        })
        .collect()
}

/// What an accepted set did: the parameters as stored now (for the parameter event) and
/// the ones whose value changed (for the node).
#[derive(Debug, Default, PartialEq)]
pub struct Applied {
    pub accepted: Vec<(String, ParamValue)>,
    pub changed: Vec<ParameterChange>,
}

impl Applied {
    fn record(&mut self, store: &ParameterStore, name: &str, before: Option<ParamValue>) {
        if let Some(now) = store.get(name).cloned() {
            if before.as_ref() != Some(&now) {
                self.changed.push(ParameterChange {
                    name: name.to_string(),
                    value: now.clone(),
                });
            }
            self.accepted.push((name.to_string(), now));
        }
    }
}

fn result(ok: Result<(), String>) -> raw::SetParametersResult {
    match ok {
        Ok(()) => raw::SetParametersResult {
            successful: true,
            reason: String::new(),
        },
        Err(reason) => raw::SetParametersResult {
            successful: false,
            reason,
        },
    }
}

/// `set_parameters`: each assignment on its own.
pub fn set(
    store: &mut ParameterStore,
    req: &SetParametersRequest,
) -> (SetParametersResponse, Applied) {
    let mut applied = Applied::default();
    let results = assignments(req)
        .into_iter()
        .map(|a| {
            let (name, value) = a?;
            let before = store.get(&name).cloned();
            store.set(&name, value).map_err(|e| e.reason)?;
            applied.record(store, &name, before);
            Ok(())
        })
        .map(result)
        .collect();
    (SetParametersResponse { results }, applied)
}

/// `set_parameters_atomically`: all assignments or none.
pub fn set_atomically(
    store: &mut ParameterStore,
    req: &SetParametersRequest,
) -> (SetParametersAtomicallyResponse, Applied) {
    let mut applied = Applied::default();
    let parsed: Result<Vec<(String, ParamValue)>, String> = assignments(req).into_iter().collect();
    let outcome = parsed.and_then(|list| {
        let before: Vec<Option<ParamValue>> =
            list.iter().map(|(n, _)| store.get(n).cloned()).collect();
        let r = store.set_parameters_atomically(&list);
        if !r.successful {
            return Err(r.reason);
        }
        for ((name, _), before) in list.iter().zip(before) {
            applied.record(store, name, before);
        }
        Ok(())
    });
    (
        SetParametersAtomicallyResponse {
            result: result(outcome),
        },
        applied,
    )
}

/// The servers of the six services and the `/parameter_events` writer of one node.
pub struct ParameterServices {
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    events: Publisher<raw::ParameterEvent>,
    node_name: String,
    store: Arc<Mutex<ParameterStore>>,
    changes: mpsc::UnboundedSender<ParameterChange>,
}

impl ParameterServices {
    /// Creates the servers under the node's fully qualified name (with `qos` for requests
    /// and replies) and a writer on `/parameter_events` (ros2-client's topic and QoS).
    pub fn create(
        node: &mut Node,
        events_topic: &ros2_client::dds::rustdds::Topic,
        qos: QosProfile,
        store: Arc<Mutex<ParameterStore>>,
        changes: mpsc::UnboundedSender<ParameterChange>,
    ) -> Result<ParameterServices, String> {
        let node_name = node.fully_qualified_name();
        macro_rules! server {
            ($service:literal, $kind:literal) => {{
                let name = Name::new(&node_name, $service)
                    .map_err(|e| format!("{node_name}/{}: {e:?}", $service))?;
                node.create_server(
                    ServiceMapping::Enhanced,
                    &name,
                    &ServiceTypeName::new("rcl_interfaces", $kind),
                    qos.clone(),
                    qos.clone(),
                )
                .map_err(|e| format!("{node_name}/{}: {e:?}", $service))?
            }};
        }
        Ok(ParameterServices {
            get: server!("get_parameters", "GetParameters"),
            types: server!("get_parameter_types", "GetParameterTypes"),
            set: server!("set_parameters", "SetParameters"),
            set_atomically: server!("set_parameters_atomically", "SetParametersAtomically"),
            list: server!("list_parameters", "ListParameters"),
            describe: server!("describe_parameters", "DescribeParameters"),
            events: node
                .create_publisher(events_topic, None)
                .map_err(|e| format!("/parameter_events: {e:?}"))?,
            node_name,
            store,
            changes,
        })
    }

    /// Publishes the event of an accepted set and hands the changes to the node.
    fn announce(&self, applied: Applied) {
        if !applied.accepted.is_empty() {
            let changed_parameters = applied
                .accepted
                .iter()
                .map(|(name, value)| raw::Parameter {
                    name: name.clone(),
                    value: wire_value(value),
                })
                .collect();
            let _ = self.events.publish(raw::ParameterEvent {
                stamp: ros2_client::builtin_interfaces::Time::now(),
                node: self.node_name.clone(),
                new_parameters: Vec::new(),
                changed_parameters,
                deleted_parameters: Vec::new(),
            });
        }
        for change in applied.changed {
            // The receiver may be gone (a node that ignores changes); the value is stored anyway.
            let _ = self.changes.send(change);
        }
    }

    /// Answers requests until the future is dropped.
    pub async fn serve(self) {
        let mut get = self.get.receive_request_stream();
        let mut types = self.types.receive_request_stream();
        let mut set = self.set.receive_request_stream();
        let mut set_atomically = self.set_atomically.receive_request_stream();
        let mut list = self.list.receive_request_stream();
        let mut describe = self.describe.receive_request_stream();
        let store = || self.store.lock().unwrap_or_else(|p| p.into_inner());
        loop {
            futures::select! {
                r = get.select_next_some() => if let Ok((id, req)) = r {
                    let resp = self::get(&store(), &req);
                    let _ = self.get.async_send_response(id, resp).await;
                },
                r = types.select_next_some() => if let Ok((id, req)) = r {
                    let resp = self::types(&store(), &req);
                    let _ = self.types.async_send_response(id, resp).await;
                },
                r = list.select_next_some() => if let Ok((id, req)) = r {
                    let resp = self::list(&store(), &req);
                    let _ = self.list.async_send_response(id, resp).await;
                },
                r = describe.select_next_some() => if let Ok((id, req)) = r {
                    let resp = self::describe(&store(), &req);
                    let _ = self.describe.async_send_response(id, resp).await;
                },
                r = set.select_next_some() => if let Ok((id, req)) = r {
                    let (resp, applied) = self::set(&mut store(), &req);
                    self.announce(applied);
                    let _ = self.set.async_send_response(id, resp).await;
                },
                r = set_atomically.select_next_some() => if let Ok((id, req)) = r {
                    let (resp, applied) = self::set_atomically(&mut store(), &req);
                    self.announce(applied);
                    let _ = self.set_atomically.async_send_response(id, resp).await;
                },
                complete => break,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cpr_params::ParameterType;

    fn store() -> ParameterStore {
        let mut s = ParameterStore::new();
        s.declare(
            ParameterDeclaration::new("kp", 625.0)
                .description("K_P of eq 31 (1/s²)")
                .float_range(0.0, 1e7, 0.5),
        )
        .unwrap();
        s.declare(
            ParameterDeclaration::new("rate_hz", 1000.0)
                .description("control rate (Hz)")
                .read_only(),
        )
        .unwrap();
        s.declare(ParameterDeclaration::new("cycles", 3_i64).integer_range(1, 1000, 2))
            .unwrap();
        s.declare(use_sim_time_declaration()).unwrap();
        s
    }

    fn set_request(assignments: &[(&str, ros2_client::ParameterValue)]) -> SetParametersRequest {
        SetParametersRequest {
            parameter: assignments
                .iter()
                .map(|(n, v)| raw::Parameter {
                    name: n.to_string(),
                    value: v.clone().into(),
                })
                .collect(),
        }
    }

    #[test]
    fn describe_serves_the_declared_description_range_and_read_only_flag() {
        let r = describe(
            &store(),
            &DescribeParametersRequest {
                names: vec![
                    "kp".into(),
                    "rate_hz".into(),
                    "cycles".into(),
                    "nope".into(),
                ],
            },
        );
        let kp = &r.values[0];
        assert_eq!(kp.name, "kp");
        assert_eq!(kp.r#type, ParameterType::Double.id());
        assert_eq!(kp.description, "K_P of eq 31 (1/s²)");
        assert!(!kp.read_only && !kp.dynamic_typing);
        assert_eq!(kp.floating_point_range.len(), 1);
        let range = &kp.floating_point_range[0];
        assert_eq!(
            (range.from_value, range.to_value, range.step),
            (0.0, 1e7, 0.5)
        );
        assert!(kp.integer_range.is_empty());
        assert!(r.values[1].read_only);
        assert!(r.values[1].floating_point_range.is_empty());
        let cycles = &r.values[2].integer_range[0];
        assert_eq!(
            (cycles.from_value, cycles.to_value, cycles.step),
            (1, 1000, 2)
        );
        assert_eq!(r.values[3].r#type, ParameterType::NotSet.id());
    }

    #[test]
    fn get_types_and_list_answer_from_the_store() {
        let s = store();
        let values = get(
            &s,
            &GetParametersRequest {
                names: vec!["kp".into(), "nope".into()],
            },
        )
        .values;
        assert_eq!(values[0].ptype, raw::ParameterType::DOUBLE);
        assert_eq!(values[0].double_value, 625.0);
        assert_eq!(values[1].ptype, raw::ParameterType::NOT_SET);
        let t = types(
            &s,
            &GetParameterTypesRequest {
                names: vec!["cycles".into(), "use_sim_time".into(), "nope".into()],
            },
        );
        assert_eq!(t.values, [2, 1, 0]);
        let all = list(
            &s,
            &ListParametersRequest {
                prefixes: vec![],
                depth: 0,
            },
        );
        assert_eq!(
            all.result.names,
            ["cycles", "kp", "rate_hz", "use_sim_time"]
        );
    }

    #[test]
    fn set_refuses_read_only_and_out_of_range_values_with_a_reason_and_keeps_the_others() {
        use ros2_client::ParameterValue as V;
        let mut s = store();
        let (resp, applied) = set(
            &mut s,
            &set_request(&[
                ("rate_hz", V::Double(20.0)),
                ("kp", V::Integer(600)),
                ("kp", V::Double(600.0)),
                ("kp", V::Double(600.25)),
                ("use_sim_time", V::Boolean(true)),
                ("cycles", V::NotSet),
            ]),
        );
        let ok: Vec<bool> = resp.results.iter().map(|r| r.successful).collect();
        assert_eq!(ok, [false, false, true, false, false, false]);
        assert!(
            resp.results[0].reason.contains("read-only"),
            "{:?}",
            resp.results[0]
        );
        // An integer for a double is refused, as rclcpp refuses it.
        assert!(
            resp.results[1].reason.contains("invalid type"),
            "{:?}",
            resp.results[1]
        );
        assert!(
            resp.results[3].reason.contains("step"),
            "{:?}",
            resp.results[3]
        );
        assert!(
            resp.results[5].reason.contains("unset"),
            "{:?}",
            resp.results[5]
        );
        assert_eq!(s.get_f64("kp"), Some(600.0));
        assert_eq!(s.get_f64("rate_hz"), Some(1000.0));
        assert_eq!(
            applied.changed,
            [ParameterChange {
                name: "kp".into(),
                value: ParamValue::Double(600.0)
            }]
        );
        // Setting the same value again is accepted (and announced) but is no change.
        let (resp, applied) = set(&mut s, &set_request(&[("kp", V::Double(600.0))]));
        assert!(resp.results[0].successful);
        assert_eq!(applied.accepted.len(), 1);
        assert!(applied.changed.is_empty());
    }

    #[test]
    fn set_atomically_applies_all_or_nothing() {
        use ros2_client::ParameterValue as V;
        let mut s = store();
        let (resp, applied) = set_atomically(
            &mut s,
            &set_request(&[("kp", V::Double(1.0)), ("cycles", V::Integer(2000))]),
        );
        assert!(!resp.result.successful);
        assert!(resp.result.reason.contains("cycles"), "{:?}", resp.result);
        assert_eq!(s.get_f64("kp"), Some(625.0));
        assert_eq!(applied, Applied::default());
        let (resp, applied) = set_atomically(
            &mut s,
            &set_request(&[("kp", V::Double(1.0)), ("cycles", V::Integer(5))]),
        );
        assert!(resp.result.successful, "{:?}", resp.result);
        assert_eq!(applied.changed.len(), 2);
        assert_eq!(s.get_i64("cycles"), Some(5));
    }
}
