"""JSON Schemas of Foxglove's message types, derived from the published Foxglove SDK.

PyPI's `foxglove-sdk` ships every Foxglove schema as a protobuf FileDescriptorSet
(`foxglove.messages.<Type>.get_schema()`); this module turns one into the JSON Schema of
the same message under Foxglove's JSON mapping (the one its JSON schemas and the app's JSON
decoding use): `google.protobuf.Timestamp` / `Duration` are `{sec, nsec}` objects, `bytes`
is a base64 string (`contentEncoding: base64`), an enum is its integer value, a repeated
field an array, every field required except proto3 `optional` ones. Unknown fields are
refused (`additionalProperties: false`), so a misspelt field name fails validation.
"""

import json
from typing import Any, Dict

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "required": ["sec", "nsec"],
    "additionalProperties": False,
}
_DURATION = {
    "type": "object",
    "title": "duration",
    "properties": {
        "sec": {"type": "integer"},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "required": ["sec", "nsec"],
    "additionalProperties": False,
}


def json_schema(type_name: str) -> Dict[str, Any]:
    """The JSON Schema of `foxglove.<type_name>` (e.g. "SceneUpdate")."""
    import warnings

    from google.protobuf import descriptor_pb2

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import foxglove.messages as messages

    published = getattr(messages, type_name).get_schema()
    assert published.name == f"foxglove.{type_name}", published.name
    assert published.encoding == "protobuf", published.encoding
    fds = descriptor_pb2.FileDescriptorSet.FromString(bytes(published.data))
    msgs: Dict[str, Any] = {}
    enums: Dict[str, Any] = {}
    for f in fds.file:
        for m in f.message_type:
            msgs[f".{f.package}.{m.name}"] = m
            for e in m.enum_type:
                enums[f".{f.package}.{m.name}.{e.name}"] = e
        for e in f.enum_type:
            enums[f".{f.package}.{e.name}"] = e
    F = descriptor_pb2.FieldDescriptorProto

    def field(fd: Any) -> Dict[str, Any]:
        t = fd.type
        if t in (F.TYPE_DOUBLE, F.TYPE_FLOAT):
            s: Dict[str, Any] = {"type": "number"}
        elif t in (F.TYPE_UINT32, F.TYPE_UINT64, F.TYPE_FIXED32, F.TYPE_FIXED64):
            s = {"type": "integer", "minimum": 0}
        elif t in (F.TYPE_INT32, F.TYPE_INT64, F.TYPE_SINT32, F.TYPE_SINT64,
                   F.TYPE_SFIXED32, F.TYPE_SFIXED64):
            s = {"type": "integer"}
        elif t == F.TYPE_BOOL:
            s = {"type": "boolean"}
        elif t == F.TYPE_STRING:
            s = {"type": "string"}
        elif t == F.TYPE_BYTES:
            s = {"type": "string", "contentEncoding": "base64"}
        elif t == F.TYPE_ENUM:
            e = enums[fd.type_name]
            s = {"title": fd.type_name.lstrip("."),
                 "oneOf": [{"title": v.name, "const": v.number} for v in e.value]}
        elif t == F.TYPE_MESSAGE:
            s = message(fd.type_name)
        else:  # pragma: no cover - Foxglove's schemas use none of the others
            raise AssertionError(f"unmapped protobuf type {t} of {fd.name}")
        if fd.label == F.LABEL_REPEATED:
            return {"type": "array", "items": s}
        return s

    def message(full: str) -> Dict[str, Any]:
        if full == ".google.protobuf.Timestamp":
            return dict(_TIME)
        if full == ".google.protobuf.Duration":
            return dict(_DURATION)
        m = msgs[full]
        return {
            "title": full.lstrip("."),
            "type": "object",
            "properties": {fd.name: field(fd) for fd in m.field},
            "required": [fd.name for fd in m.field if not fd.proto3_optional],
            "additionalProperties": False,
        }

    schema = message(f".foxglove.{type_name}")
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    return schema


if __name__ == "__main__":  # print the compact schema text (for the Rust constants)
    import sys

    print(json.dumps(json_schema(sys.argv[1]), separators=(",", ":")))
