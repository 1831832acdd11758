//! What differs between two settings of one kind (a dataset's spec, a training config, a
//! sweep's spec), field by field, for messages that refuse to mix them.

use serde::Serialize;
use serde_json::Value;

/// The fields whose values differ between `before` and `now`, as `field: before -> now`
/// (nested fields as `outer.inner`, lists compared whole), in field order; empty when they
/// serialise the same.
pub fn differences<T: Serialize>(before: &T, now: &T) -> Vec<String> {
    let (Ok(a), Ok(b)) = (serde_json::to_value(before), serde_json::to_value(now)) else {
        return vec!["(the two cannot be compared field by field)".into()];
    };
    let mut out = Vec::new();
    compare("", &a, &b, &mut out);
    out
}

/// [`differences`] joined for a message: `"a: 1 -> 2; b: x -> y"`.
pub fn describe_differences<T: Serialize>(before: &T, now: &T) -> String {
    let list = differences(before, now);
    if list.is_empty() { "no field differs".into() } else { list.join("; ") }
}

fn compare(path: &str, a: &Value, b: &Value, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys = x.keys().chain(y.keys().filter(|k| !x.contains_key(*k)));
            for key in keys {
                let field = if path.is_empty() { key.clone() } else { format!("{path}.{key}") };
                compare(&field, x.get(key).unwrap_or(&Value::Null), y.get(key).unwrap_or(&Value::Null), out);
            }
        }
        _ if a != b => out.push(format!("{path}: {a} -> {b}")),
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Inner {
        size: usize,
    }

    #[derive(Serialize)]
    struct Spec {
        task: &'static str,
        cameras: Vec<&'static str>,
        inner: Inner,
    }

    #[test]
    fn names_each_differing_field_with_both_values() {
        let a = Spec { task: "reach-easy", cameras: vec!["wrist"], inner: Inner { size: 32 } };
        let b = Spec { task: "reach-easy", cameras: vec!["wrist", "front"], inner: Inner { size: 96 } };
        assert_eq!(differences(&a, &b), vec![r#"cameras: ["wrist"] -> ["wrist","front"]"#, "inner.size: 32 -> 96"]);
        assert_eq!(describe_differences(&a, &a), "no field differs");
    }
}
