//! A ROS 2 node on ros2-client with the project's conventions: its own DDS
//! domain from `ROS_DOMAIN_ID`, ROS's QoS defaults, names resolved like rcl
//! does, the background spinner on its own thread, and a clean shutdown.

use std::{fmt::Write as _, thread::JoinHandle};

use ftc_msgs::{
    ftc_interfaces::{
        InjectFaultResponse, LoadScenarioResponse, ResetEpisodeResponse, SwapPolicyResponse,
    },
    std_srvs::{SetBoolResponse, TriggerResponse},
    type_description_interfaces::GetTypeDescription,
    RosMessage, RosService,
};
use ros2_client::{
    dds::rustdds::Topic, Client, Context, ContextOptions, CreateError, MessageTypeName, Name, Node,
    NodeName, NodeOptions, Publisher, QosProfile, RmwRequestId, Server, ServiceTypeName,
    Subscription, WriteError,
};

use crate::{
    env,
    env::Remap,
    qos,
    shared::Shared,
    shared::SharedBuffer,
    type_description::{self, TypeCache},
    RosArgs, RosError,
};

/// A node with its DDS context and its spinner.
///
/// The spinner (started by [`start_spinner`](Self::start_spinner)) answers
/// the parameter services and tracks discovery; without it `ros2 param` finds
/// nothing. Dropping a `RosNode` stops the spinner and waits for its thread
/// before the node and context go, so the node leaves the ROS graph at once.
pub struct RosNode {
    spinner: Option<JoinHandle<()>>,
    /// The types of the node's endpoints, for `~/get_type_description`.
    types: TypeCache,
    /// `-r FROM:=TO` rules for topic and service names ([`RosArgs::remaps`]).
    remaps: Vec<Remap>,
    // Field order is drop order: the node before its context.
    node: Node,
    context: Context,
}

impl RosNode {
    /// A node `namespace/name` in DDS domain `domain_id`.
    pub fn new(
        domain_id: u16,
        namespace: &str,
        name: &str,
        options: NodeOptions,
    ) -> Result<Self, RosError> {
        if domain_id > env::DOMAIN_ID_MAX {
            return Err(RosError::InvalidDomainId {
                value: domain_id.to_string(),
                reason: format!("out of range; use 0..={}", env::DOMAIN_ID_MAX),
            });
        }
        let node_name = node_name(namespace, name)?;
        let context = Context::with_options(ContextOptions::new().domain_id(domain_id))
            .map_err(creating(format!("DDS context on domain {domain_id}")))?;
        Self::on_context(context, node_name, namespace, name, options)
    }

    /// The node `node_name` (`namespace/name`, for errors) on `context`.
    fn on_context(
        context: Context,
        node_name: NodeName,
        namespace: &str,
        name: &str,
        options: NodeOptions,
    ) -> Result<Self, RosError> {
        let node = context
            .new_node(node_name, options)
            .map_err(creating(format!("node {namespace}/{name}")))?;
        crate::logging::attach_rosout(node.logging_handle());
        Ok(Self {
            spinner: None,
            types: TypeCache::with_client_library_endpoints(),
            remaps: Vec::new(),
            node,
            context,
        })
    }

    /// A second node `namespace/name` in the same process and DDS
    /// participant as `self` (as ROS 2 composition puts several nodes in
    /// one process): it shows in the graph on its own, with its own
    /// parameters once its spinner runs.
    pub fn sibling(
        &self,
        namespace: &str,
        name: &str,
        options: NodeOptions,
    ) -> Result<Self, RosError> {
        let node_name = node_name(namespace, name)?;
        let mut sibling =
            Self::on_context(self.context.clone(), node_name, namespace, name, options)?;
        sibling.remaps.clone_from(&self.remaps);
        Ok(sibling)
    }

    /// A node on the domain of `ROS_DOMAIN_ID`, named `default_namespace /
    /// default_name` unless `ros_args` remaps them (`-r __node:=`, `-r __ns:=`).
    /// Parameter overrides in `ros_args` are for [`ParamTable::install`](crate::ParamTable::install).
    pub fn from_env(
        default_namespace: &str,
        default_name: &str,
        ros_args: &RosArgs,
        options: NodeOptions,
    ) -> Result<Self, RosError> {
        let domain_id = env::domain_id_from_env()?;
        let namespace = ros_args.namespace.as_deref().unwrap_or(default_namespace);
        let name = ros_args.node_name.as_deref().unwrap_or(default_name);
        let mut node = Self::new(domain_id, namespace, name, options)?;
        node.remaps.clone_from(&ros_args.remaps);
        Ok(node)
    }

    /// Starts the spinner on a thread of its own, with the node's
    /// `~/get_type_description` service beside the parameter services. Call
    /// it once the node's entities exist; calling it twice is an error.
    pub fn start_spinner(&mut self) -> Result<(), RosError> {
        if self.spinner.is_some() {
            return Err(RosError::Create {
                what: "spinner".into(),
                reason: "already running".into(),
            });
        }
        let type_server = self.server::<GetTypeDescription>("~/get_type_description")?;
        let spinner = self.node.spinner().map_err(|e| RosError::Create {
            what: "spinner".into(),
            reason: e.to_string(),
        })?;
        let name = self.node.fully_qualified_name();
        let types = self.types.clone();
        let handle = std::thread::Builder::new()
            .name("ros-spinner".into())
            .spawn(move || {
                let serve_types = async {
                    type_description::serve(type_server, types, name.clone()).await;
                    Ok(())
                };
                if let Err(e) = smol::block_on(smol::future::or(spinner.spin(), serve_types)) {
                    log::error!("spinner of {name} stopped: {e}");
                }
            })
            .map_err(|e| RosError::Create {
                what: "spinner thread".into(),
                reason: e.to_string(),
            })?;
        self.spinner = Some(handle);
        Ok(())
    }

    /// The types of the node's endpoints, as `~/get_type_description`
    /// answers for them.
    pub fn type_cache(&self) -> &TypeCache {
        &self.types
    }

    /// Whether the spinner thread runs.
    pub fn spinner_running(&self) -> bool {
        self.spinner.as_ref().is_some_and(|h| !h.is_finished())
    }

    /// The ros2-client node, for what these helpers do not cover.
    pub fn node(&self) -> &Node {
        &self.node
    }

    /// The ros2-client node, mutably (entity creation needs it).
    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }

    /// The DDS context.
    pub fn context(&self) -> &Context {
        &self.context
    }

    /// DDS domain of the node.
    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    /// Fully qualified node name, e.g. `/panda_sim`.
    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// Resolves a topic or service name against this node (see
    /// [`resolve_name`]), then applies the first `-r FROM:=TO` rule whose
    /// FROM resolves to the same name (rules with a `NODE:` prefix only on
    /// that node), as rcl does.
    pub fn resolve(&self, name: &str) -> Result<String, RosError> {
        let (ns, fqn) = (self.node.namespace(), self.node.fully_qualified_name());
        let full = resolve_name(ns, &fqn, name)?;
        let plain = fqn.rsplit('/').next().unwrap_or_default();
        for rule in &self.remaps {
            if rule.node.as_deref().is_some_and(|n| n != plain) {
                continue;
            }
            if resolve_name(ns, &fqn, &rule.from)? == full {
                return resolve_name(ns, &fqn, &rule.to);
            }
        }
        Ok(full)
    }

    fn ros_name(&self, name: &str) -> Result<(String, Name), RosError> {
        let full = self.resolve(name)?;
        let parsed = Name::parse(&full).map_err(|e| RosError::InvalidName {
            name: name.to_owned(),
            reason: format!("{e:?}"),
        })?;
        Ok((full, parsed))
    }

    /// The topic `topic` of `M` with `qos`, resolved: its full name, the
    /// DDS topic, and the error of creating `what` ("publisher on") on it.
    fn topic<M: RosMessage>(
        &self,
        what: &str,
        topic: &str,
        qos: &QosProfile,
    ) -> Result<(String, Topic, impl Fn(CreateError) -> RosError), RosError> {
        let (full, name) = self.ros_name(topic)?;
        self.types.register(M::type_hash());
        let create = creating(format!("{what} {full} ({})", M::ros_name()));
        let topic = self
            .node
            .create_topic(&name, message_type::<M>(), qos)
            .map_err(&create)?;
        Ok((full, topic, create))
    }

    /// A publisher of `M` on `topic` with `qos` (see [`qos`](crate::qos)).
    pub fn publisher<M: RosMessage + ros2_client::Message>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
    ) -> Result<RosPublisher<M>, RosError> {
        let (full, topic, create) = self.topic::<M>("publisher on", topic, qos)?;
        let publisher = self
            .node
            .create_publisher::<Shared<M>>(&topic, Some(qos.clone()))
            .map_err(create)?;
        Ok(RosPublisher {
            publisher,
            topic: full,
            sent: 0,
            dropped: 0,
        })
    }

    /// A subscription to `M` on `topic` with `qos`.
    pub fn subscription<M: RosMessage + ros2_client::Message + 'static>(
        &mut self,
        topic: &str,
        qos: &QosProfile,
    ) -> Result<Subscription<M>, RosError> {
        let (_, topic, create) = self.topic::<M>("subscription to", topic, qos)?;
        self.node
            .create_subscription::<M>(&topic, Some(qos.clone()))
            .map_err(create)
    }

    /// A server or client (`what`) of service `S` at `service`, made by
    /// `create` from the resolved name and the service type.
    fn service_endpoint<S: RosService, T>(
        &mut self,
        what: &str,
        service: &str,
        create: impl FnOnce(&mut Node, &Name, &ServiceTypeName) -> Result<T, CreateError>,
    ) -> Result<T, RosError> {
        let (full, name) = self.ros_name(service)?;
        self.types.register(S::type_hash());
        create(&mut self.node, &name, &service_type::<S>())
            .map_err(creating(format!("{what} {full} ({})", S::ros_name())))
    }

    /// A server of service `S` at `service`, with the mapping and QoS that
    /// rmw_fastrtps clients need.
    pub fn server<S>(&mut self, service: &str) -> Result<Server<S::Request, S::Response>, RosError>
    where
        S: RosService,
        S::Request: ros2_client::Message + 'static,
        S::Response: ros2_client::Message + 'static,
    {
        self.service_endpoint::<S, _>("server", service, |node, name, ty| {
            node.create_server(
                qos::SERVICE_MAPPING,
                name,
                ty,
                qos::services(),
                qos::services(),
            )
        })
    }

    /// A client of service `S` at `service`.
    pub fn client<S>(&mut self, service: &str) -> Result<Client<S::Request, S::Response>, RosError>
    where
        S: RosService,
        S::Request: ros2_client::Message + 'static,
        S::Response: ros2_client::Message + 'static,
    {
        self.service_endpoint::<S, _>("client", service, |node, name, ty| {
            node.create_client(
                qos::SERVICE_MAPPING,
                name,
                ty,
                qos::services(),
                qos::services(),
            )
        })
    }

    /// Stops the spinner and waits for its thread; the node leaves the graph
    /// when `self` is dropped right after. Dropping does the same.
    pub fn shutdown(mut self) {
        self.stop_spinner();
    }

    fn stop_spinner(&mut self) {
        if let Some(handle) = self.spinner.take() {
            self.node.stop_spinner();
            if handle.join().is_err() {
                log::error!(
                    "spinner thread of {} panicked",
                    self.node.fully_qualified_name()
                );
            }
        }
    }
}

/// The error of the DDS layer failing to create `what`.
fn creating<E: std::fmt::Display>(what: String) -> impl Fn(E) -> RosError {
    move |e| RosError::Create {
        what: what.clone(),
        reason: e.to_string(),
    }
}

impl Drop for RosNode {
    fn drop(&mut self) {
        self.stop_spinner();
    }
}

/// The ros2-client name of a message type.
/// With its type hash, which every endpoint of the type then announces in
/// its USER_DATA, as rmw does (`ros2 topic info -v` shows it).
pub fn message_type<M: RosMessage>() -> MessageTypeName {
    let name = MessageTypeName::new(M::TYPE_NAME.package, M::TYPE_NAME.name);
    match M::type_hash() {
        Some(h) => name.with_type_hash(h),
        None => name,
    }
}

/// The ros2-client name of a service type, with its type hash (announced on
/// its request and reply topics).
pub fn service_type<S: RosService>() -> ServiceTypeName {
    let name = ServiceTypeName::new(S::TYPE_NAME.package, S::TYPE_NAME.name);
    match S::type_hash() {
        Some(h) => name.with_type_hash(h),
        None => name,
    }
}

/// A checked node name (rcl's rules: base name of letters, digits and `_`,
/// not starting with a digit; namespace absolute, `/`-separated tokens of
/// the same characters).
pub fn node_name(namespace: &str, name: &str) -> Result<NodeName, RosError> {
    let bad = |reason: String| RosError::InvalidNodeName {
        namespace: namespace.to_owned(),
        name: name.to_owned(),
        reason,
    };
    if name.is_empty() {
        return Err(bad("the node name is empty".into()));
    }
    if !is_token(name) {
        return Err(bad(
            "a node name is letters, digits and '_', not starting with a digit".into(),
        ));
    }
    if !namespace.starts_with('/') {
        return Err(bad("the namespace must be absolute (start with '/')".into()));
    }
    if namespace != "/" && !namespace[1..].split('/').all(is_token) {
        return Err(bad("namespace tokens are letters, digits and '_', not starting with a digit, one '/' apart, no trailing '/'".into()));
    }
    NodeName::new(namespace, name).map_err(|e| bad(format!("{e:?}")))
}

fn is_token(s: &str) -> bool {
    !s.is_empty()
        && s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.contains("__")
}

/// Resolves a topic or service name as rcl does: `/x` is absolute, `~/x` is
/// under the node (`/ns/node/x`), `x` is under the node's namespace
/// (`/ns/x`). Always returns an absolute name.
///
/// ros2-client resolves relative names itself but turns `x` in the root
/// namespace into `rt//x`; resolving first avoids that.
pub fn resolve_name(namespace: &str, node_fqn: &str, name: &str) -> Result<String, RosError> {
    let bad = |reason: &str| RosError::InvalidName {
        name: name.to_owned(),
        reason: reason.to_owned(),
    };
    let full = if name == "~" {
        node_fqn.to_owned()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{node_fqn}/{rest}")
    } else if name.starts_with('~') {
        return Err(bad("'~' must be followed by '/'"));
    } else if name.starts_with('/') {
        name.to_owned()
    } else if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{namespace}/{name}")
    };
    if full.len() < 2 || !full[1..].split('/').all(is_token) {
        return Err(bad("tokens are letters, digits and '_', not starting with a digit, one '/' apart, no trailing '/'"));
    }
    Ok(full)
}

/// A publisher that publishes [`SharedBuffer`]s by handle, never blocks on a
/// reliable reader when created with [`qos::realtime_topic`], and counts
/// what it sent and what was refused.
pub struct RosPublisher<M: RosMessage> {
    publisher: Publisher<Shared<M>>,
    topic: String,
    sent: u64,
    dropped: u64,
}

impl<M: RosMessage> RosPublisher<M> {
    /// Publishes the message in `buffer` without copying it. `Ok(false)` if
    /// the send window was full (the sample was dropped and counted).
    pub fn publish(&mut self, buffer: &SharedBuffer<M>) -> Result<bool, RosError> {
        self.send(buffer.share())
    }

    /// Publishes a one-off message.
    pub fn publish_value(&mut self, msg: M) -> Result<bool, RosError> {
        self.send(SharedBuffer::new(msg).share())
    }

    fn send(&mut self, msg: Shared<M>) -> Result<bool, RosError> {
        match self.publisher.publish(msg) {
            Ok(()) => {
                self.sent += 1;
                Ok(true)
            }
            Err(WriteError::WouldBlock { .. }) => {
                self.dropped += 1;
                Ok(false)
            }
            Err(e) => Err(RosError::Publish {
                topic: self.topic.clone(),
                reason: e.to_string(),
            }),
        }
    }

    /// Resolved topic name.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// Samples published.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Samples refused because a reliable reader's window was full.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Subscriptions currently matched (needs the spinner).
    pub fn subscription_count(&self, node: &RosNode) -> usize {
        self.publisher.get_subscription_count(node.node())
    }
}

/// Longest text field of a service response, in bytes. A bad request can
/// make an answer long (an error quotes the bad value: a 5,000-character
/// joint name, a long path); the answer quotes enough of it to recognise and
/// says how long it was, so it stays readable in a terminal.
///
/// History: the bound was first set to keep replies below DDS fragmentation
/// (~1.2 kB on loopback), because RustDDS 0.15.1 mis-framed a DATA_FRAG that
/// carries inline QoS (a reply's sample identity) and such a reply, and the
/// later ones to that client, never reached an rclpy (Fast DDS) client. That
/// is fixed in the vendored RustDDS (third_party/README.md,
/// `rustdds-0.15.1-datafrag-inline-qos.patch`); fragmented replies arrive.
pub const MAX_RESPONSE_MESSAGE: usize = 800;

/// Cuts `message` to [`MAX_RESPONSE_MESSAGE`] bytes (on a character
/// boundary), ending it with `…` and how long it was; a shorter one is left
/// as it is.
pub fn bound_message(message: &mut String) {
    bound_text(message, MAX_RESPONSE_MESSAGE);
}

/// Cuts `text` to at most `max` bytes (on a character boundary), ending it
/// with `… (cut, N bytes in all)` when there is room for that, else with `…`.
pub fn bound_text(text: &mut String, max: usize) {
    if text.len() <= max {
        return;
    }
    let total = text.len();
    let mut suffix = String::with_capacity(40);
    let _ = write!(suffix, "… (cut, {total} bytes in all)");
    if suffix.len() * 2 > max {
        suffix.clear();
        suffix.push('…');
    }
    let mut cut = max.saturating_sub(suffix.len());
    while !text.is_char_boundary(cut) {
        cut -= 1;
    }
    text.truncate(cut);
    if text.len() + suffix.len() <= max {
        text.push_str(&suffix);
    }
}

/// A service response whose text fields can be cut to
/// [`MAX_RESPONSE_MESSAGE`] bytes. [`serve_pending`] and [`send_response`] call
/// [`bound`](Self::bound) on every response they send.
pub trait BoundedResponse {
    /// Cuts the response's text fields (together at most
    /// [`MAX_RESPONSE_MESSAGE`] bytes).
    fn bound(&mut self);
}

macro_rules! bounded_by_message {
    ($($t:ty),* $(,)?) => {$(
        impl BoundedResponse for $t {
            fn bound(&mut self) {
                bound_message(&mut self.message);
            }
        }
    )*};
}

bounded_by_message!(
    TriggerResponse,
    SetBoolResponse,
    InjectFaultResponse,
    LoadScenarioResponse,
    ResetEpisodeResponse,
);

/// Room kept for `content_hash` (`"sha256:"` and 64 hex digits).
const CONTENT_HASH_ROOM: usize = 80;

impl BoundedResponse for SwapPolicyResponse {
    fn bound(&mut self) {
        bound_text(&mut self.content_hash, CONTENT_HASH_ROOM);
        bound_text(
            &mut self.message,
            MAX_RESPONSE_MESSAGE - self.content_hash.len().max(CONTENT_HASH_ROOM),
        );
    }
}

/// Sends `response` to request `id`, its text cut first (see
/// [`BoundedResponse`]). Use it instead of `Server::send_response` so that
/// every answer is bounded.
pub fn send_response<Req, Resp>(
    server: &Server<Req, Resp>,
    id: RmwRequestId,
    mut response: Resp,
) -> ros2_client::WriteResult<(), ()>
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + BoundedResponse + 'static,
{
    response.bound();
    server.send_response(id, response)
}

/// Answers every request waiting at `server` with `handler`, without
/// blocking; returns how many were answered. For a node's synchronous loop,
/// called once per cycle. Every response is bounded ([`BoundedResponse`])
/// before it is sent. Receive and send errors are logged and skipped.
pub fn serve_pending<Req, Resp>(
    server: &Server<Req, Resp>,
    mut handler: impl FnMut(Req) -> Resp,
) -> usize
where
    Req: ros2_client::Message + 'static,
    Resp: ros2_client::Message + BoundedResponse + 'static,
{
    let mut answered = 0;
    loop {
        match server.receive_request() {
            Ok(Some((id, req))) => {
                let resp = handler(req);
                match send_response(server, id, resp) {
                    Ok(()) => answered += 1,
                    Err(e) => log::warn!("could not send a service response: {e}"),
                }
            }
            Ok(None) => return answered,
            Err(e) => {
                log::warn!("could not read a service request: {e}");
                return answered;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_resolve_like_rcl() {
        assert_eq!(
            resolve_name("/", "/sim", "joint_states").unwrap(),
            "/joint_states"
        );
        assert_eq!(
            resolve_name("/robot", "/robot/sim", "joint_states").unwrap(),
            "/robot/joint_states"
        );
        assert_eq!(
            resolve_name("/robot", "/robot/sim", "/clock").unwrap(),
            "/clock"
        );
        assert_eq!(
            resolve_name("/", "/sim", "~/inject_fault").unwrap(),
            "/sim/inject_fault"
        );
        assert_eq!(resolve_name("/a", "/a/sim", "~").unwrap(), "/a/sim");
        for bad in ["", "/", "x/", "//x", "1x", "a b", "~x", "a__b"] {
            assert!(resolve_name("/", "/sim", bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn node_names_follow_rcl_rules() {
        assert!(node_name("/", "panda_sim").is_ok());
        assert!(node_name("/ftc/robot", "panda_sim").is_ok());
        for (ns, n) in [
            ("/", ""),
            ("/", "1sim"),
            ("/", "a-b"),
            ("ftc", "sim"),
            ("/ftc/", "sim"),
            ("//", "sim"),
        ] {
            let err = node_name(ns, n).unwrap_err().to_string();
            assert!(err.contains(n) || err.contains(ns), "{err}");
        }
    }

    #[test]
    fn long_response_text_is_cut_on_a_character_boundary_with_an_ellipsis() {
        let mut short = "a short answer".to_owned();
        bound_message(&mut short);
        assert_eq!(short, "a short answer");

        let mut resp = InjectFaultResponse {
            success: false,
            message: format!("unknown joint \"{}\"", "é".repeat(3000)),
        };
        resp.bound();
        assert!(
            resp.message.len() <= MAX_RESPONSE_MESSAGE,
            "{}",
            resp.message.len()
        );
        assert!(
            resp.message.starts_with("unknown joint \"éé"),
            "{}",
            resp.message
        );
        assert!(
            resp.message.ends_with("… (cut, 6016 bytes in all)"),
            "{}",
            resp.message
        );

        let mut tiny = "abcdefghij".to_owned();
        bound_text(&mut tiny, 6);
        assert_eq!(tiny, "abc…");

        let mut swap = SwapPolicyResponse {
            success: false,
            message: "x".repeat(5000),
            content_hash: "y".repeat(5000),
        };
        swap.bound();
        assert!(swap.message.len() + swap.content_hash.len() <= MAX_RESPONSE_MESSAGE);
        assert!(swap.content_hash.len() <= CONTENT_HASH_ROOM);
        assert!(swap.message.ends_with("… (cut, 5000 bytes in all)"));
        assert!(swap.content_hash.ends_with("… (cut, 5000 bytes in all)"));
    }

    /// What reaches the wire: the CDR of a bounded response (with the
    /// 24-byte request header of the enhanced mapping) stays within one
    /// kilobyte, whatever the request quoted.
    #[test]
    fn a_bounded_response_serializes_within_a_kilobyte() {
        let mut resp = LoadScenarioResponse {
            success: false,
            message: "d".repeat(100_000),
        };
        resp.bound();
        let bytes = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&resp).unwrap();
        assert!(bytes.len() + 24 < 1024, "{} bytes", bytes.len());
    }

    #[test]
    fn domain_ids_above_the_range_are_refused_before_dds() {
        let err = RosNode::new(150, "/", "x", NodeOptions::new())
            .err()
            .unwrap()
            .to_string();
        assert!(err.contains("150") && err.contains("0..=101"), "{err}");
    }
}
