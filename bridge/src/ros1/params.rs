//! The node's private (`~`) parameters from the ROS parameter server.
//!
//! `getParam("/<node>")` on the master returns the node's whole private namespace as one
//! XML-RPC struct (what `<param>` tags inside a roslaunch `<node>` or `rosparam set
//! /agrinav/...` put there). [`NodeSettings::apply_params`] lays it over the settings: a
//! parameter that is set wins over the command line and the config file. Unknown names are an
//! error, like unknown config keys. Controller parameters go under `~controller/` with the
//! config's own section and key names (`~controller/control/max_speed_mps`) and become
//! `--set section.key=value` overrides.
//!
//! roslibrust has no parameter-server client, so this is one XML-RPC call (`serde_xmlrpc`,
//! the codec roslibrust itself uses) over a blocking HTTP/1.0 POST with timeouts.

use super::node::NodeSettings;
use serde_xmlrpc::Value;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;
use thiserror::Error;

/// Largest parameter-server reply read (bytes).
const MAX_REPLY: u64 = 4 << 20;

/// Why parameters could not be read or applied.
#[derive(Debug, Error)]
pub enum ParamError {
    /// The master URI is not `http://host:port[/]`.
    #[error("master URI {0:?} is not http://host:port")]
    Uri(String),
    /// Connecting, sending or receiving failed.
    #[error("parameter server at {uri}: {source}")]
    Io {
        /// Master URI.
        uri: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The reply is not an HTTP 200 XML-RPC response of the expected shape.
    #[error("parameter server reply: {0}")]
    Reply(String),
    /// The master answered getParam with an error code.
    #[error("getParam {key}: code {code}: {message}")]
    Master {
        /// Key asked for.
        key: String,
        /// Status code.
        code: i32,
        /// Status message.
        message: String,
    },
    /// A parameter has the wrong type.
    #[error("parameter ~{name}: expected {expected}")]
    Type {
        /// Parameter name.
        name: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A parameter the node does not know.
    #[error("unknown parameter ~{0} (known: {known})", known = KNOWN.join(", "))]
    Unknown(String),
}

/// The private parameters the node reads.
pub const KNOWN: &[&str] = &[
    "config",
    "controller/<section>/<key>",
    "scan_topic",
    "image_topic",
    "compressed",
    "odom_topic",
    "camera_info_topic",
    "cmd_vel_topic",
    "obstacles_topic",
    "status_topic",
    "mask_topic",
    "base_frame",
    "lidar_pose",
    "scan_stale_ms",
    "input_stale_ms",
];

fn host_port(uri: &str) -> Result<&str, ParamError> {
    let rest = uri
        .strip_prefix("http://")
        .ok_or_else(|| ParamError::Uri(uri.into()))?;
    let hp = rest.split('/').next().unwrap_or("");
    if hp.is_empty() || !hp.contains(':') {
        return Err(ParamError::Uri(uri.into()));
    }
    Ok(hp)
}

/// Calls `getParam(caller_id, key)`; `Ok(None)` when the key is not set.
pub fn get_param(
    master_uri: &str,
    caller_id: &str,
    key: &str,
    timeout: Duration,
) -> Result<Option<Value>, ParamError> {
    let hp = host_port(master_uri)?;
    let io = |source| ParamError::Io {
        uri: master_uri.into(),
        source,
    };
    let body = serde_xmlrpc::request_to_string(
        "getParam",
        vec![Value::String(caller_id.into()), Value::String(key.into())],
    )
    .map_err(|e| ParamError::Reply(e.to_string()))?;
    let addr = hp
        .to_socket_addrs()
        .map_err(io)?
        .next()
        .ok_or_else(|| ParamError::Uri(master_uri.into()))?;
    let mut stream = TcpStream::connect_timeout(&addr, timeout).map_err(io)?;
    stream.set_read_timeout(Some(timeout)).map_err(io)?;
    stream.set_write_timeout(Some(timeout)).map_err(io)?;
    let request = format!(
        "POST / HTTP/1.0\r\nHost: {hp}\r\nContent-Type: text/xml\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    );
    stream.write_all(request.as_bytes()).map_err(io)?;
    let mut reply = Vec::new();
    stream.take(MAX_REPLY).read_to_end(&mut reply).map_err(io)?;
    let text = String::from_utf8(reply).map_err(|_| ParamError::Reply("not UTF-8".into()))?;
    let (head, xml) = text
        .split_once("\r\n\r\n")
        .ok_or_else(|| ParamError::Reply("no HTTP header".into()))?;
    if !head.lines().next().is_some_and(|l| l.contains(" 200")) {
        return Err(ParamError::Reply(
            head.lines().next().unwrap_or("").to_owned(),
        ));
    }
    let (code, message, value): (i32, String, Value) =
        serde_xmlrpc::response_from_str(xml).map_err(|e| ParamError::Reply(e.to_string()))?;
    match code {
        1 => Ok(Some(value)),
        // -1: "Parameter [...] is not set"
        -1 => Ok(None),
        _ => Err(ParamError::Master {
            key: key.into(),
            code,
            message,
        }),
    }
}

/// The node's private namespace as a map (empty when nothing is set).
pub fn private_params(
    master_uri: &str,
    node_name: &str,
    timeout: Duration,
) -> Result<BTreeMap<String, Value>, ParamError> {
    let ns = format!("/{}", node_name.trim_start_matches('/'));
    match get_param(master_uri, &ns, &ns, timeout)? {
        None => Ok(BTreeMap::new()),
        Some(Value::Struct(m)) => Ok(m),
        Some(_) => Err(ParamError::Reply(format!(
            "{ns} is a value, not a namespace"
        ))),
    }
}

/// What the parameters say beyond [`NodeSettings`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct NodeParams {
    /// `~config`: the controller TOML file.
    pub config: Option<String>,
    /// `~lidar_pose`: `"x,y,yaw"` (or a list of three numbers, rendered so).
    pub lidar_pose: Option<String>,
    /// `~controller/...` as `section.key=value` overrides, applied after the config's.
    pub controller_sets: Vec<String>,
}

fn as_string(name: &str, v: &Value) -> Result<String, ParamError> {
    match v {
        Value::String(s) => Ok(s.clone()),
        _ => Err(ParamError::Type {
            name: name.into(),
            expected: "a string",
        }),
    }
}

fn as_number(name: &str, v: &Value) -> Result<f64, ParamError> {
    match v {
        Value::Int(i) => Ok(f64::from(*i)),
        Value::Int64(i) => Ok(*i as f64),
        Value::Double(d) => Ok(*d),
        _ => Err(ParamError::Type {
            name: name.into(),
            expected: "a number",
        }),
    }
}

fn as_ms(name: &str, v: &Value) -> Result<u64, ParamError> {
    match v {
        Value::Int(i) if *i >= 0 => Ok(*i as u64),
        Value::Int64(i) if *i >= 0 => Ok(*i as u64),
        _ => Err(ParamError::Type {
            name: name.into(),
            expected: "a non-negative integer (ms)",
        }),
    }
}

/// A parameter value as a TOML literal for `Config::with_overrides`.
fn toml_literal(name: &str, v: &Value) -> Result<String, ParamError> {
    Ok(match v {
        Value::Bool(b) => b.to_string(),
        Value::Int(i) => i.to_string(),
        Value::Int64(i) => i.to_string(),
        Value::Double(d) if d.is_finite() => format!("{d:?}"),
        Value::String(s) => serde_json::to_string(s).map_err(|_| ParamError::Type {
            name: name.into(),
            expected: "a plain string",
        })?,
        Value::Array(items) => {
            let parts: Result<Vec<String>, ParamError> =
                items.iter().map(|i| toml_literal(name, i)).collect();
            format!("[{}]", parts?.join(", "))
        }
        _ => {
            return Err(ParamError::Type {
                name: name.into(),
                expected: "a bool, number, string or list",
            });
        }
    })
}

/// `controller/a/b` = v -> `a.b=v` (nested structs flattened).
fn flatten(prefix: &str, v: &Value, out: &mut Vec<String>) -> Result<(), ParamError> {
    match v {
        Value::Struct(m) => {
            for (k, v) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out)?;
            }
            Ok(())
        }
        _ if prefix.is_empty() => Err(ParamError::Type {
            name: "controller".into(),
            expected: "a namespace (controller/<section>/<key>)",
        }),
        _ => {
            let name = format!("controller/{}", prefix.replace('.', "/"));
            out.push(format!("{prefix}={}", toml_literal(&name, v)?));
            Ok(())
        }
    }
}

impl NodeSettings {
    /// Lays the private parameters `p` over these settings (see the module doc).
    pub fn apply_params(&mut self, p: &BTreeMap<String, Value>) -> Result<NodeParams, ParamError> {
        let mut extra = NodeParams::default();
        for (name, v) in p {
            let topic = match name.as_str() {
                "scan_topic" => Some(&mut self.scan_topic),
                "image_topic" => Some(&mut self.image_topic),
                "odom_topic" => Some(&mut self.odom_topic),
                "camera_info_topic" => Some(&mut self.camera_info_topic),
                "cmd_vel_topic" => Some(&mut self.cmd_vel_topic),
                "obstacles_topic" => Some(&mut self.obstacles_topic),
                "status_topic" => Some(&mut self.status_topic),
                "mask_topic" => Some(&mut self.mask_topic),
                "base_frame" => Some(&mut self.base_frame),
                _ => None,
            };
            if let Some(field) = topic {
                *field = as_string(name, v)?;
                continue;
            }
            match name.as_str() {
                "compressed" => {
                    self.compressed = match v {
                        Value::Bool(b) => *b,
                        _ => {
                            return Err(ParamError::Type {
                                name: name.clone(),
                                expected: "a bool",
                            });
                        }
                    }
                }
                "scan_stale_ms" => self.scan_stale_ms = as_ms(name, v)?,
                "input_stale_ms" => self.input_stale_ms = as_ms(name, v)?,
                "config" => extra.config = Some(as_string(name, v)?),
                "lidar_pose" => {
                    extra.lidar_pose = Some(match v {
                        Value::Array(items) => {
                            let n: Result<Vec<String>, ParamError> = items
                                .iter()
                                .map(|i| as_number(name, i).map(|x| x.to_string()))
                                .collect();
                            n?.join(",")
                        }
                        _ => as_string(name, v)?,
                    })
                }
                "controller" => flatten("", v, &mut extra.controller_sets)?,
                _ => return Err(ParamError::Unknown(name.clone())),
            }
        }
        Ok(extra)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(items: &[(&str, Value)]) -> BTreeMap<String, Value> {
        items
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect()
    }

    #[test]
    fn params_override_settings_and_become_controller_sets() {
        let mut s = NodeSettings::default();
        let controller = Value::Struct(map(&[(
            "control",
            Value::Struct(map(&[("max_speed_mps", Value::Double(0.3))])),
        )]));
        let p = map(&[
            ("scan_topic", Value::String("/front/scan".into())),
            ("compressed", Value::Bool(true)),
            ("scan_stale_ms", Value::Int(250)),
            (
                "lidar_pose",
                Value::Array(vec![Value::Double(0.1), Value::Int(0), Value::Double(-0.5)]),
            ),
            ("controller", controller),
        ]);
        let extra = s.apply_params(&p).unwrap();
        assert_eq!(s.scan_topic, "/front/scan");
        assert!(s.compressed);
        assert_eq!(s.scan_stale_ms, 250);
        assert_eq!(extra.lidar_pose.as_deref(), Some("0.1,0,-0.5"));
        assert_eq!(extra.controller_sets, vec!["control.max_speed_mps=0.3"]);
        let cfg = agrinav_controller::Config::default()
            .with_overrides(&extra.controller_sets)
            .unwrap();
        assert_eq!(cfg.control.max_speed_mps, 0.3);
    }

    #[test]
    fn wrong_types_and_unknown_names_are_errors() {
        let mut s = NodeSettings::default();
        let bad = map(&[("scan_stale_ms", Value::String("fast".into()))]);
        assert!(matches!(s.apply_params(&bad), Err(ParamError::Type { .. })));
        let unknown = map(&[("scan_topc", Value::String("/x".into()))]);
        let e = s.apply_params(&unknown).unwrap_err();
        assert!(e.to_string().contains("~scan_topc"), "{e}");
        assert!(matches!(host_port("ftp://x"), Err(ParamError::Uri(_))));
    }
}
