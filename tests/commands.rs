//! Who may steer a robot, on the wire: a request that commands a robot goes to
//! `dmplab/robots/<robot>/execute/<task>` (the robot in the key, where the routers' access
//! control sees it) and its policy is published on `dmplab/robots/<robot>/trajectory`; a plain
//! query (`dmplab/generalizer/<task>/query`) that names a robot, and an execute request whose
//! payload names another robot than its key, get a typed `INVALID_ARGUMENT` and publish nothing.
//! The access control itself is checked by the namespaced lab (deploy/lab/run.sh).
//!
//! "Published nothing" is checked by order, not by waiting: the generalizer publishes a
//! trajectory before it replies, on one session, so if the first trajectory sample a
//! subscriber gets after refused requests is that of a later accepted one, the refused ones
//! published none.

use dmplab_client::Client;
use dmplab_proto::codec::{Format, decode, encode};
use dmplab_proto::keys;
use dmplab_proto::v1::{self, ErrorCode};
use std::time::Duration;
use zenoh::Session;
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::Subscriber;
use zenoh::sample::Sample;

mod common;
use common::{
    open, reaching_batch, reaching_examples, request, start_generalizer, start_library, tempdir,
    wait_alive,
};

/// The library and a generalizer on sessions of their own, the reaching task stored, and a
/// client session.
struct Lab {
    client: Session,
    api: Client,
    /// The generalizer's session: to wait until its publications reach a new subscriber.
    generalizer_session: Session,
    _library: common::Library,
    _generalizer: dmplab_generalizer::GeneralizerService,
}

async fn lab(name: &str) -> Lab {
    let library = start_library(&tempdir(name), "commands-library").await;
    let (generalizer, generalizer_session) =
        start_generalizer(&library.endpoint, "commands-generalizer").await;
    let client = open(&[], std::slice::from_ref(&library.endpoint)).await;
    wait_alive(&client, "generalizer", "*").await;
    wait_alive(&client, "library", "*").await;
    let api = Client::new(client.clone());
    api.store(&reaching_batch("reach", &reaching_examples()))
        .await
        .unwrap();
    Lab {
        client,
        api,
        generalizer_session,
        _library: library,
        _generalizer: generalizer,
    }
}

impl Lab {
    /// A subscriber to `key`, declared and known to the generalizer's session (its publisher on
    /// `key` matches), so that nothing the generalizer publishes after this is missed.
    async fn subscribe(&self, key: &str) -> Subscriber<FifoChannelHandler<Sample>> {
        let subscriber = self.client.declare_subscriber(key).await.unwrap();
        let publisher = self
            .generalizer_session
            .declare_publisher(key.to_string())
            .await
            .unwrap();
        wait_matching(&publisher, "the generalizer never saw the subscriber").await;
        subscriber
    }

    /// A put of `request` on `key`, once the generalizer's subscriber of `key` is known here.
    async fn put(&self, key: &str, request: &v1::GeneralizeRequest) {
        let publisher = self
            .client
            .declare_publisher(key.to_string())
            .await
            .unwrap();
        wait_matching(&publisher, "no generalizer subscribes").await;
        publisher
            .put(encode(Format::Protobuf, request))
            .await
            .unwrap();
    }
}

/// Waits (4 s at most) until a subscriber matches `publisher`; panics with `otherwise`.
async fn wait_matching(publisher: &zenoh::pubsub::Publisher<'_>, otherwise: &str) {
    for _ in 0..400 {
        if publisher.matching_status().await.unwrap().matching() {
            return;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    panic!("{otherwise}: {}", publisher.key_expr());
}

/// The next sample of `subscriber` (10 s at most), decoded.
async fn next<M: prost::Message + Default + serde::de::DeserializeOwned>(
    subscriber: &Subscriber<FifoChannelHandler<Sample>>,
) -> M {
    let sample = tokio::time::timeout(Duration::from_secs(10), subscriber.recv_async())
        .await
        .expect("nothing was published within 10 s")
        .unwrap();
    decode(Format::Protobuf, &sample.payload().to_bytes()).unwrap()
}

fn invalid_robot(e: &v1::Error) -> bool {
    e.code == ErrorCode::InvalidArgument as i32 && e.field == "robot"
}

fn answer_error(reply: &v1::GeneralizeReply) -> &v1::Error {
    match &reply.result {
        Some(v1::generalize_reply::Result::Error(e)) => e,
        other => panic!("expected an error, got {other:?}"),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_plain_query_naming_a_robot_is_refused_with_the_execute_key_to_use() {
    let lab = lab("plain-robot").await;
    let trajectories = lab.subscribe(&keys::robot_trajectory("arm")).await;
    let answers = lab.subscribe(&keys::policy("reach", "put-named")).await;
    let q = [0.35, -0.05];

    // By get: the typed error names the key to send the request to.
    let mut named = request("reach", &q, "get-named");
    named.robot = "arm".into();
    let e = lab.api.generalize(&named).await.unwrap_err();
    assert!(invalid_robot(&e), "{e:?}");
    assert!(
        e.message.contains("dmplab/robots/arm/execute/reach"),
        "{}",
        e.message
    );

    // By put: the same error, as the answer on the policies key.
    let mut named = request("reach", &q, "put-named");
    named.robot = "arm".into();
    lab.put(&keys::generalizer_query("reach"), &named).await;
    let reply: v1::GeneralizeReply = next(&answers).await;
    assert_eq!(reply.request_id, "put-named");
    let e = answer_error(&reply);
    assert!(invalid_robot(e), "{e:?}");
    assert!(
        e.message.contains("dmplab/robots/arm/execute/reach"),
        "{}",
        e.message
    );

    // A plain query without a robot is served as before, and sends the robot nothing.
    let plain = lab
        .api
        .generalize(&request("reach", &q, "plain"))
        .await
        .unwrap();
    assert_eq!(plain.robot, "");

    // Neither refused request (nor the plain query) published a trajectory: the first one the
    // robot gets is that of the execute request sent after them.
    let executed = lab
        .api
        .execute("arm", &request("reach", &q, "after"))
        .await
        .unwrap();
    let first: v1::Policy = next(&trajectories).await;
    assert_eq!(first.request_id, "after");
    assert_eq!(first.robot, "arm");
    assert_eq!(executed.request_id, "after");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_execute_request_whose_payload_names_another_robot_is_refused() {
    let lab = lab("other-robot").await;
    let arm = lab.subscribe(&keys::robot_trajectory("arm")).await;
    let hoap = lab.subscribe(&keys::robot_trajectory("hoap")).await;
    let answers = lab.subscribe(&keys::policy("reach", "put-other")).await;
    let q = [0.35, -0.05];

    let mut other = request("reach", &q, "get-other");
    other.robot = "hoap".into();
    let e = lab.api.execute("arm", &other).await.unwrap_err();
    assert!(invalid_robot(&e), "{e:?}");
    assert!(e.message.contains("\"hoap\""), "{}", e.message);

    let mut other = request("reach", &q, "put-other");
    other.robot = "hoap".into();
    lab.put(&keys::robot_execute("arm", "reach"), &other).await;
    let reply: v1::GeneralizeReply = next(&answers).await;
    assert!(invalid_robot(answer_error(&reply)), "{reply:?}");

    // The payload may repeat the key's robot.
    let mut same = request("reach", &q, "same");
    same.robot = "arm".into();
    let p = lab.api.execute("arm", &same).await.unwrap();
    assert_eq!(p.robot, "arm");
    // Neither arm nor hoap got the refused requests: the first policy each robot gets is that
    // of an accepted request sent after them.
    lab.api
        .execute("hoap", &request("reach", &q, "hoap-after"))
        .await
        .unwrap();
    let first: v1::Policy = next(&arm).await;
    assert_eq!(
        (first.request_id.as_str(), first.robot.as_str()),
        ("same", "arm")
    );
    let first: v1::Policy = next(&hoap).await;
    assert_eq!(
        (first.request_id.as_str(), first.robot.as_str()),
        ("hoap-after", "hoap")
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn execute_answers_like_a_query_and_publishes_the_policy_on_the_robots_trajectory() {
    let lab = lab("execute").await;
    let trajectories = lab.subscribe(&keys::robot_trajectory("arm")).await;
    let answers = lab.subscribe(&keys::policy("reach", "exec-put")).await;
    let q = [0.37, -0.13];

    // By get: the reply is the policy of the plain query, addressed to the robot.
    let plain = lab
        .api
        .generalize(&request("reach", &q, "exec-get"))
        .await
        .unwrap();
    let executed = lab
        .api
        .execute("arm", &request("reach", &q, "exec-get"))
        .await
        .unwrap();
    assert_eq!(executed.robot, "arm");
    assert_eq!(executed.weights, plain.weights);
    assert_eq!(executed.goal, plain.goal);
    let sent: v1::Policy = next(&trajectories).await;
    assert_eq!(sent.request_id, "exec-get");
    assert_eq!(sent.robot, "arm");
    assert_eq!(sent.weights, plain.weights);

    // By put: the answer on the policies key, and the same policy on the trajectory key.
    lab.put(
        &keys::robot_execute("arm", "reach"),
        &request("reach", &q, "exec-put"),
    )
    .await;
    let reply: v1::GeneralizeReply = next(&answers).await;
    let Some(v1::generalize_reply::Result::Policy(answered)) = reply.result else {
        panic!("{reply:?}");
    };
    assert_eq!(answered.robot, "arm");
    let sent: v1::Policy = next(&trajectories).await;
    assert_eq!(sent.request_id, "exec-put");
    assert_eq!(sent.weights, answered.weights);

    // A robot id that cannot be a key chunk (a space) is refused from the key too.
    let e = lab
        .api
        .execute("a b", &request("reach", &q, "odd"))
        .await
        .unwrap_err();
    assert!(invalid_robot(&e), "{e:?}");
}
