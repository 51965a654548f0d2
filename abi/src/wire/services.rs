//! The iceoryx2 objects of a run: its config (root folder, file prefix),
//! node, the request/reply/wake services of each worker, their ports, and
//! the list of the run's live nodes. Both binaries build them only here.

use std::time::Duration;

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};

use super::error::{WireError, wire_err};
use super::layout::{MAX_WORKERS, PAYLOAD_ALIGN, ReplyHeader, RequestHeader};
use super::names::{
    MAX_SOCKET_PATH, run_root, shm_prefix, validate_run_name, worst_case_socket_path_len,
};

/// The iceoryx2 config of a run: its own root path and file prefix, and
/// no automatic clean-up surprises beyond iceoryx2's defaults (dead nodes
/// of this run are removed when a node is created).
pub fn run_config(run_name: &str) -> Result<Config, WireError> {
    validate_run_name(run_name)?;
    let socket_len = worst_case_socket_path_len(run_name);
    if socket_len > MAX_SOCKET_PATH {
        return Err(WireError(format!(
            "the temporary folder {} is too long for iceoryx2's event sockets ({socket_len} of at most {MAX_SOCKET_PATH} bytes): set TMPDIR to a shorter path",
            std::env::temp_dir().display()
        )));
    }
    crate::runtime_dir::ensure().map_err(WireError)?;
    let mut cfg = Config::default();
    let mut root = run_root(run_name)
        .into_os_string()
        .into_string()
        .map_err(|p| {
            WireError(format!(
                "temporary folder {p:?} is not UTF-8: set TMPDIR to a plain path"
            ))
        })?;
    root.push('/');
    let root = Path::new(root.as_bytes()).map_err(|e| {
        wire_err(
            format!("iceoryx2 rejects root path {root:?} (set TMPDIR to a shorter path)"),
            e,
        )
    })?;
    cfg.global.set_root_path(&root);
    cfg.global.prefix = FileName::new(shm_prefix(run_name).as_bytes())
        .map_err(|e| wire_err("iceoryx2 rejects the file prefix", e))?;
    Ok(cfg)
}

/// Creates a node of the run. `name` is for humans (`host`, `worker-3`).
pub fn create_node(run_name: &str, name: &str) -> Result<Node<ipc::Service>, WireError> {
    let cfg = run_config(run_name)?;
    let node_name: NodeName = name
        .try_into()
        .map_err(|e| wire_err(format!("bad node name {name:?}"), e))?;
    NodeBuilder::new()
        .name(&node_name)
        // The trainer and the server own SIGINT/SIGTERM themselves.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .config(&cfg)
        .create::<ipc::Service>()
        .map_err(|e| {
            wire_err(
                format!("cannot create iceoryx2 node {name:?} of run {run_name:?}"),
                e,
            )
        })
        .and_then(|node| {
            // The one segment iceoryx2 makes world-writable (see there).
            crate::runtime_dir::restrict_to_owner(&super::run_shm_files(run_name))
                .map_err(WireError)?;
            Ok(node)
        })
}

fn service_name(run_name: &str, tail: &str) -> Result<ServiceName, WireError> {
    let name = format!("cliplab/{run_name}/{tail}");
    name.as_str()
        .try_into()
        .map_err(|e| wire_err(format!("bad service name {name:?}"), e))
}

/// The request service's port factory.
pub type RequestService = publish_subscribe::PortFactory<ipc::Service, [u8], RequestHeader>;
/// The reply service's port factory.
pub type ReplyService = publish_subscribe::PortFactory<ipc::Service, [u8], ReplyHeader>;
/// An event service's port factory.
pub type EventService = event::PortFactory<ipc::Service>;
pub type RequestPublisher = Publisher<ipc::Service, [u8], RequestHeader>;
pub type RequestSubscriber = Subscriber<ipc::Service, [u8], RequestHeader>;
pub type ReplyPublisher = Publisher<ipc::Service, [u8], ReplyHeader>;
pub type ReplySubscriber = Subscriber<ipc::Service, [u8], ReplyHeader>;
pub type WakeNotifier = Notifier<ipc::Service>;
pub type WakeListener = Listener<ipc::Service>;

/// Opens (or creates) worker `worker_id`'s request service.
///
/// Limits (explicit, because a publisher preallocates
/// `max_subscribers * (buffer + borrowed) + history + loaned` samples): two
/// publishers and two subscribers, so a restarted peer can join while the
/// dead one is still registered; buffer 2, since a repeated hello may queue
/// behind another; history 0.
pub fn open_request_service(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<RequestService, WireError> {
    open_worker_service(node, run_name, worker_id, "request", (2, 2))
}

/// Opens (or creates) worker `worker_id`'s reply service.
///
/// One subscriber (the host), buffer 1, one borrowed sample (the step the
/// trainer is reading), history 0: with one loaned sample the worker's
/// publisher holds 3 samples. Two publishers, so a restarted worker can
/// publish before the dead one is cleaned.
pub fn open_reply_service(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<ReplyService, WireError> {
    open_worker_service(node, run_name, worker_id, "reply", (1, 1))
}

/// Opens (or creates) the publish-subscribe service `w{worker_id}/{kind}`:
/// `[u8]` payload behind a `Header`, two publishers, `(subscribers, buffer)`:
/// how many subscribers and how many samples each may queue, one borrowed
/// sample each, history 0, 4 nodes.
fn open_worker_service<Header: std::fmt::Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
    kind: &str,
    (subscribers, buffer): (usize, usize),
) -> Result<publish_subscribe::PortFactory<ipc::Service, [u8], Header>, WireError> {
    node.service_builder(&service_name(run_name, &format!("w{worker_id}/{kind}"))?)
        .publish_subscribe::<[u8]>()
        .user_header::<Header>()
        .payload_alignment(
            Alignment::new(PAYLOAD_ALIGN).ok_or_else(|| WireError("bad alignment".into()))?,
        )
        .max_publishers(2)
        .max_subscribers(subscribers)
        .max_nodes(4)
        .history_size(0)
        .subscriber_max_buffer_size(buffer)
        .subscriber_max_borrowed_samples(1)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| {
            wire_err(
                format!("cannot open the {kind} service of worker {worker_id}"),
                e,
            )
        })
}

/// Opens (or creates) worker `worker_id`'s wake-up event (host to worker).
pub fn open_worker_wake(
    node: &Node<ipc::Service>,
    run_name: &str,
    worker_id: usize,
) -> Result<EventService, WireError> {
    node.service_builder(&service_name(run_name, &format!("w{worker_id}/wake"))?)
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .max_nodes(4)
        .event_id_max_value(1)
        .open_or_create()
        .map_err(|e| {
            wire_err(
                format!("cannot open the wake-up event of worker {worker_id}"),
                e,
            )
        })
}

/// Opens (or creates) the host's wake-up event (every worker to the host).
pub fn open_host_wake(
    node: &Node<ipc::Service>,
    run_name: &str,
) -> Result<EventService, WireError> {
    node.service_builder(&service_name(run_name, "wake-host")?)
        .event()
        .max_notifiers(2 * MAX_WORKERS)
        .max_listeners(2)
        .max_nodes(2 * MAX_WORKERS + 2)
        .event_id_max_value(MAX_WORKERS)
        .open_or_create()
        .map_err(|e| wire_err("cannot open the host's wake-up event", e))
}

/// A publisher with one loaned sample, fixed size (`Static`), sized for
/// `capacity` payload bytes: with the service limits above it preallocates
/// 3 samples. Both directions use it (`what` names the port in errors).
fn static_publisher<Header: std::fmt::Debug + ZeroCopySend>(
    service: &publish_subscribe::PortFactory<ipc::Service, [u8], Header>,
    capacity: usize,
    what: &str,
) -> Result<Publisher<ipc::Service, [u8], Header>, WireError> {
    service
        .publisher_builder()
        .initial_max_slice_len(capacity.max(1))
        .allocation_strategy(AllocationStrategy::Static)
        .max_loaned_samples(1)
        .create()
        .map_err(|e| wire_err(format!("cannot create the {what} publisher"), e))
}

/// A subscriber that queues up to `buffer` samples.
fn subscriber<Header: std::fmt::Debug + ZeroCopySend>(
    service: &publish_subscribe::PortFactory<ipc::Service, [u8], Header>,
    buffer: usize,
    what: &str,
) -> Result<Subscriber<ipc::Service, [u8], Header>, WireError> {
    service
        .subscriber_builder()
        .buffer_size(buffer)
        .create()
        .map_err(|e| wire_err(format!("cannot create the {what} subscriber"), e))
}

/// The host's publisher on a worker's request service, sized for `capacity`
/// payload bytes.
pub fn request_publisher(
    service: &RequestService,
    capacity: usize,
) -> Result<RequestPublisher, WireError> {
    static_publisher(service, capacity, "request")
}

/// The worker's subscriber on its request service (buffer 2, as the service).
pub fn request_subscriber(service: &RequestService) -> Result<RequestSubscriber, WireError> {
    subscriber(service, 2, "request")
}

/// The worker's publisher on its reply service, sized for `capacity`
/// payload bytes.
pub fn reply_publisher(
    service: &ReplyService,
    capacity: usize,
) -> Result<ReplyPublisher, WireError> {
    static_publisher(service, capacity, "reply")
}

/// The host's subscriber on a worker's reply service (buffer 1, as the service).
pub fn reply_subscriber(service: &ReplyService) -> Result<ReplySubscriber, WireError> {
    subscriber(service, 1, "reply")
}

/// A notifier on an event service, signalling `event_id`.
pub fn notifier(service: &EventService, event_id: usize) -> Result<WakeNotifier, WireError> {
    service
        .notifier_builder()
        .default_event_id(EventId::new(event_id))
        .create()
        .map_err(|e| wire_err("cannot create a wake-up notifier", e))
}

/// A listener on an event service.
pub fn listener(service: &EventService) -> Result<WakeListener, WireError> {
    service
        .listener_builder()
        .create()
        .map_err(|e| wire_err("cannot create a wake-up listener", e))
}

/// A node of a run whose process is alive.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AliveNode {
    pub name: String,
    pub pid: i32,
}

/// The run's nodes whose processes are alive (dead ones are skipped).
pub fn alive_nodes_of_run(run_name: &str) -> Result<Vec<AliveNode>, WireError> {
    let cfg = run_config(run_name)?;
    if !run_root(run_name).exists() {
        return Ok(Vec::new());
    }
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Alive(view) = state {
            use iceoryx2::node::NodeView;
            if let Some(details) = view.details() {
                alive.push(AliveNode {
                    name: details.name().to_string(),
                    pid: details.process_id().value(),
                });
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| wire_err(format!("cannot list the nodes of run {run_name:?}"), e))?;
    Ok(alive)
}

/// How often a worker checks that its host is alive while idle, and how
/// often the host checks its workers while waiting. Both bound how fast a
/// death is noticed.
pub const LIVENESS_TICK: Duration = Duration::from_millis(50);

#[cfg(test)]
mod tests {
    use super::super::names::MAX_RUN_NAME_LEN;
    use super::*;

    #[test]
    fn the_longest_run_name_gets_a_config() {
        assert!(run_config(&"x".repeat(MAX_RUN_NAME_LEN)).is_ok());
    }
}
