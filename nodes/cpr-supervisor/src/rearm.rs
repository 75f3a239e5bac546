//! Re-arming after an accepted reset: the controller's latch and the drive's enable.

use cpr_cores::supervisor::SupervisorCore;
use cpr_msgs::std_msgs::Bool;
use cpr_msgs::std_srvs::{SetBool, SetBoolRequest, Trigger, TriggerRequest};
use cpr_ros::node::ServiceClient;
use cpr_ros::{Logger, Wire};
use ros2_client::Publisher;
use std::sync::Arc;
use std::time::Duration;

/// `~/reset` at `now`: refused while a cause persists; else /cpr/estop false and, when the
/// core says so, the controller and the drive re-armed in the background. The reply.
pub fn answer_reset(
    core: &mut SupervisorCore,
    now: f64,
    estop: &Publisher<Bool>,
    controller: &Arc<ServiceClient<Trigger>>,
    bridge: &Arc<ServiceClient<SetBool>>,
    log: &Logger,
) -> (bool, String) {
    match core.reset(now) {
        Ok(accepted) if accepted.rearm => {
            let _ = estop.publish(Bool { data: false });
            tokio::spawn(rearm(
                Arc::clone(controller),
                Arc::clone(bridge),
                log.clone(),
            ));
            (true, format!("{}; re-arming the controller and the drive; the trajectory stays STOPPED until its reset", accepted.message))
        }
        Ok(accepted) => {
            let _ = estop.publish(Bool { data: false });
            (true, format!("{}; now reset the controller (~/reset), enable the bridge (~/enable) and reset the trajectory", accepted.message))
        }
        Err(m) => (false, m),
    }
}

/// After a reset: once /cpr/estop false has reached them, clear the controller's latch and
/// re-enable the drive (each retried for up to 3 s; the outcome is logged).
async fn rearm(
    controller: Arc<ServiceClient<Trigger>>,
    bridge: Arc<ServiceClient<SetBool>>,
    log: Logger,
) {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(3);
    let (mut c, mut b) = (None, None);
    while tokio::time::Instant::now() < deadline && (c.is_none() || b.is_none()) {
        tokio::time::sleep(Duration::from_millis(200)).await;
        if c.is_none() {
            let reply = tokio::time::timeout(Duration::from_secs(1), async {
                let id = controller
                    .async_send_request(Wire(TriggerRequest::default()))
                    .await
                    .ok()?;
                controller.async_receive_response(id).await.ok()
            });
            c = reply
                .await
                .ok()
                .flatten()
                .filter(|Wire(r)| r.success)
                .map(|Wire(r)| r.message);
        }
        if b.is_none() {
            let reply = tokio::time::timeout(Duration::from_secs(1), async {
                let id = bridge
                    .async_send_request(Wire(SetBoolRequest { data: true }))
                    .await
                    .ok()?;
                bridge.async_receive_response(id).await.ok()
            });
            b = reply
                .await
                .ok()
                .flatten()
                .filter(|Wire(r)| r.success)
                .map(|Wire(r)| r.message);
        }
    }
    match (c, b) {
        (Some(c), Some(b)) => log.info(&format!("re-armed: controller: {c}; drive: {b}")),
        (c, b) => log.warn(&format!(
            "re-arm incomplete: controller: {}; drive: {} (call their services by hand)",
            c.unwrap_or_else(|| "no success".into()),
            b.unwrap_or_else(|| "no success".into())
        )),
    }
}
