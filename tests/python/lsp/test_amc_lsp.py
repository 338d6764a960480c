"""End to end: `amc lsp` driven by a real LSP client (pytest-lsp) over stdio, on the bundled missions.

Run from the Rust suite (tests/suite/lsp.rs) with AMC_BIN pointing at the `amc` binary and AMC_ROOT at
the workspace.
"""

import os
import pathlib
import re

import pytest
import pytest_lsp
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient

AMC = os.environ["AMC_BIN"]
ROOT = pathlib.Path(os.environ["AMC_ROOT"])
MISSIONS = sorted((ROOT / "missions").glob("*.mission"))


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[AMC, "lsp"]))
async def client(lsp_client: LanguageClient):
    result = await lsp_client.initialize_session(
        types.InitializeParams(
            capabilities=types.ClientCapabilities(),
            root_uri=ROOT.as_uri(),
        )
    )
    assert result.capabilities.hover_provider
    assert result.capabilities.document_formatting_provider
    yield
    await lsp_client.shutdown_session()


def position(text: str, needle: str, shift: int = 0) -> types.Position:
    """The LSP position (UTF-16 columns) of the first `needle` in `text`, plus `shift`."""
    at = text.index(needle) + shift
    line = text.count("\n", 0, at)
    start = text.rfind("\n", 0, at) + 1
    return types.Position(line=line, character=len(text[start:at].encode("utf-16-le")) // 2)


def in_code(text: str, pattern: str) -> int:
    """The offset of the first match of `pattern` outside comments."""
    start = 0
    for line in text.splitlines(keepends=True):
        code = line.split("//")[0]
        m = re.search(pattern, code)
        if m:
            return start + m.start()
        start += len(line)
    raise AssertionError(f"no {pattern}")


def position_of(text: str, at: int) -> types.Position:
    line = text.count("\n", 0, at)
    start = text.rfind("\n", 0, at) + 1
    return types.Position(line=line, character=len(text[start:at].encode("utf-16-le")) // 2)


async def open_doc(client: LanguageClient, path: pathlib.Path, text: str):
    uri = path.as_uri()
    client.text_document_did_open(
        types.DidOpenTextDocumentParams(
            text_document=types.TextDocumentItem(uri=uri, language_id="amc-mission", version=1, text=text)
        )
    )
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    return uri


@pytest.mark.parametrize("mission", MISSIONS, ids=lambda p: p.stem)
async def test_bundled_mission_session(client: LanguageClient, mission: pathlib.Path):
    text = mission.read_text()
    uri = await open_doc(client, mission, text)
    assert list(client.diagnostics[uri]) == [], "a bundled mission has no problems"
    doc = types.TextDocumentIdentifier(uri=uri)

    # Hover on the robot: declared in the stdlib.
    at = position(text, "robot: neo_arm3", 8)
    hover = await client.text_document_hover_async(types.HoverParams(text_document=doc, position=at))
    assert "stdlib/neo_arm3.mission" in hover.contents.value

    # Hover on a quantity: its value in SI.
    cm = in_code(text, r"\d cm\b") + 2
    first_cm = position_of(text, cm - 1)
    hover = await client.text_document_hover_async(types.HoverParams(text_document=doc, position=first_cm))
    assert hover is not None and " cm = " in hover.contents.value and " m`" in hover.contents.value

    # Definition of the world, then its references.
    at = position(text, "world: ", 8)
    found = await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=at))
    world_name = text[text.index("world: ") + 7 :].split()[0]
    assert found.uri == uri and found.range.start == position(text, f"world {world_name}", 6)
    refs = await client.text_document_references_async(
        types.ReferenceParams(
            text_document=doc, position=at, context=types.ReferenceContext(include_declaration=True)
        )
    )
    assert len(refs) == 2

    # Definition into the stdlib's virtual document, and its text.
    at = position(text, "robot: neo_arm3", 9)
    found = await client.text_document_definition_async(types.DefinitionParams(text_document=doc, position=at))
    assert found.uri == "amc-stdlib:/neo_arm3.mission"
    content = await client.protocol.send_request_async("amc/virtualDocument", {"uri": found.uri})
    assert "robot neo_arm3" in content.text

    # Completion of a waypoint's fields.
    at = position(text, "config { ", 9)
    items = await client.text_document_completion_async(types.CompletionParams(text_document=doc, position=at))
    labels = [i.label for i in (items.items if hasattr(items, "items") else items)]
    assert labels == ["position", "yaw", "arm"]

    # The outline.
    symbols = await client.text_document_document_symbol_async(types.DocumentSymbolParams(text_document=doc))
    assert world_name in [s.name for s in symbols]

    # The bundled missions are formatted: no edits.
    edits = await client.text_document_formatting_async(
        types.DocumentFormattingParams(
            text_document=doc, options=types.FormattingOptions(tab_size=2, insert_spaces=True)
        )
    )
    assert list(edits) == []

    # A change that breaks a unit: the diagnostic and its quick fix.
    broken = text[:cm] + "cmm" + text[cm + 2 :]
    client.text_document_did_change(
        types.DidChangeTextDocumentParams(
            text_document=types.VersionedTextDocumentIdentifier(uri=uri, version=2),
            content_changes=[types.TextDocumentContentChangeWholeDocument(text=broken)],
        )
    )
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    diags = client.diagnostics[uri]
    assert [d.code for d in diags] == ["AMC0301"], diags
    assert diags[0].code_description.href == "amc-explain:/AMC0301"
    actions = await client.text_document_code_action_async(
        types.CodeActionParams(
            text_document=doc, range=diags[0].range, context=types.CodeActionContext(diagnostics=diags)
        )
    )
    assert len(actions) == 1
    edit = actions[0].edit.changes[uri][0]
    assert edit.new_text == "cm"


async def test_garbage_gets_diagnostics_and_positions_out_of_range_get_answers(client: LanguageClient, tmp_path):
    path = tmp_path / "garbage.mission"
    uri = await open_doc(client, path, "\x00\x01 mission {{{ ]] é→ \ufffd" * 50)
    assert client.diagnostics[uri], "garbage is reported"
    doc = types.TextDocumentIdentifier(uri=uri)
    far = types.Position(line=10_000, character=10_000)
    assert await client.text_document_hover_async(types.HoverParams(text_document=doc, position=far)) is None
    # Still serving.
    symbols = await client.text_document_document_symbol_async(types.DocumentSymbolParams(text_document=doc))
    assert list(symbols) == []
