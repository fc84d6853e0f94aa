"""Property-based run of the OpenAPI schema against the real server: no 5xx, responses match the schema.

Drives schemathesis' case strategies with hypothesis directly (its pytest plugin does not support
this pytest), a few examples per operation so the run stays short.
"""

from __future__ import annotations

import schemathesis
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (
    content_type_conformance,
    response_headers_conformance,
    response_schema_conformance,
    status_code_conformance,
)

CHECKS = [not_a_server_error, status_code_conformance, content_type_conformance, response_headers_conformance,
          response_schema_conformance]
EXAMPLES_PER_OPERATION = 8


def test_api_conforms_to_its_schema(server):
    schema = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
    operations = [result.ok() for result in schema.get_all_operations()]
    assert len(operations) >= 12
    failures: list[str] = []
    calls: dict[str, int] = {}
    options_sent: list[dict] = []
    for operation in operations:

        @given(case=operation.as_strategy())
        @settings(max_examples=EXAMPLES_PER_OPERATION, deadline=None, suppress_health_check=list(HealthCheck),
                  derandomize=True, database=None)
        def run(case):
            calls[case.operation.label] = calls.get(case.operation.label, 0) + 1
            body = getattr(case.body, "body", case.body)  # multipart parts, with or without their content types
            if isinstance(body, dict) and isinstance(body.get("options"), dict):
                options_sent.append(body["options"])
            case.call_and_validate(checks=CHECKS, timeout=30)

        try:
            run()
        except Exception as exc:  # collect every operation's failure, then report them together
            failures.append(f"{operation.label}: {exc}"[:3000])
    assert not failures, "\n\n".join(failures)
    assert set(calls) == {op.label for op in operations}, "some operations were never exercised"
    # the options part is typed by GenerateOptions, so the uploads carry real options objects
    assert options_sent and any(options_sent), options_sent[:3]
