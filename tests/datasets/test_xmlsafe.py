"""hmtt.datasets.xmlsafe: entity/DTD attacks are refused, sizes bounded, errors located."""

from __future__ import annotations

import pytest

from hmtt.datasets import xmlsafe
from hmtt.datasets.formats import load_annotation
from hmtt.errors import FormatError, UnsafeXMLError

BILLION_LAUGHS = b"""<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol9 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
]>
<dataset name="x"><frame number="0"><objectlist/><grouplist/></frame>&lol9;</dataset>
"""


def _xxe(target: str) -> bytes:
    return (f'<?xml version="1.0"?>\n<!DOCTYPE dataset [\n'
            f'  <!ENTITY secret SYSTEM "file://{target}">\n]>\n'
            '<dataset name="&secret;"><frame number="0"><objectlist/></frame></dataset>\n'
            ).encode()


def test_billion_laughs_is_rejected_before_expansion(tmp_path):
    p = tmp_path / "lol.xml"
    p.write_bytes(BILLION_LAUGHS)
    with pytest.raises(UnsafeXMLError) as ei:
        xmlsafe.parse_xml(p)
    assert str(p) in str(ei.value)
    assert ei.value.line == 3  # the first <!ENTITY
    with pytest.raises(UnsafeXMLError):
        load_annotation(p, format="caviar")


def test_external_entity_never_reads_the_local_file(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT-4242")
    p = tmp_path / "xxe.xml"
    p.write_bytes(_xxe(str(secret)))
    with pytest.raises(UnsafeXMLError) as ei:
        xmlsafe.parse_xml(p)
    assert "TOP-SECRET" not in str(ei.value)
    assert str(p) in str(ei.value)
    # through every reader too: the error never carries the secret
    for fmt in ("hmtt", "caviar", "pets", "cvat"):
        with pytest.raises(UnsafeXMLError) as ei:
            load_annotation(p, format=fmt)
        assert "TOP-SECRET" not in str(ei.value)


def test_external_entity_in_utf16_document_is_rejected(tmp_path):
    secret = tmp_path / "secret.txt"
    secret.write_text("TOP-SECRET-CONTENT-4242")
    doc = _xxe(str(secret)).decode().replace('version="1.0"?>', 'version="1.0" encoding="UTF-16"?>')
    with pytest.raises(UnsafeXMLError):
        xmlsafe.parse_xml(doc.encode("utf-16"))
    with pytest.raises(UnsafeXMLError):
        xmlsafe.parse_xml(doc.encode("utf-16-le"))  # no BOM


def test_external_dtd_is_rejected(tmp_path):
    dtd = tmp_path / "evil.dtd"
    dtd.write_text('<!ENTITY x "EVIL-DTD-WAS-LOADED">')
    for kind in (f'SYSTEM "file://{dtd}"', f'PUBLIC "-//X//DTD X//EN" "file://{dtd}"'):
        data = f'<?xml version="1.0"?>\n<!DOCTYPE dataset {kind}>\n<dataset name="a"/>\n'.encode()
        with pytest.raises(UnsafeXMLError) as ei:
            xmlsafe.parse_xml(data, name="evil.xml")
        assert "evil.xml" in str(ei.value) and "EVIL" not in str(ei.value)
        assert ei.value.element == "!DOCTYPE"


def test_plain_doctype_without_entities_is_accepted():
    tree = xmlsafe.parse_xml(b'<?xml version="1.0"?>\n<!DOCTYPE dataset>\n<dataset name="a"/>')
    assert tree.getroot().get("name") == "a"


def test_attribute_defaults_are_refused_not_injected(tmp_path):
    # lxml gives an ATTLIST default to an element lacking the attribute (el.get): a frame
    # without its number would be read as frame 7 of a CAVIAR file
    p = tmp_path / "att.xml"
    p.write_bytes(b'<?xml version="1.0"?>\n<!DOCTYPE dataset [\n'
                  b'  <!ATTLIST frame number CDATA "7">\n]>\n'
                  b'<dataset name="x"><frame><objectlist/><grouplist/></frame></dataset>\n')
    with pytest.raises(UnsafeXMLError) as ei:
        load_annotation(p, format="caviar")
    assert str(p) in str(ei.value) and ei.value.line == 3 and "ATTLIST" in str(ei.value)
    # declarations that add nothing to the document stay accepted
    tree = xmlsafe.parse_xml(b'<!DOCTYPE r [<!ELEMENT r EMPTY>]><r/>')
    assert tree.getroot().attrib == {}


def test_undeclared_entity_reference_is_malformed():
    with pytest.raises(FormatError) as ei:
        xmlsafe.parse_xml(b'<dataset name="a">\n&nope;</dataset>', name="u.xml")
    assert ei.value.path == "u.xml"


def test_oversize_is_rejected_by_argument_and_environment(tmp_path, monkeypatch):
    p = tmp_path / "big.xml"
    p.write_bytes(b"<dataset>" + b" " * 5000 + b"</dataset>")
    assert xmlsafe.parse_xml(p).getroot().tag == "dataset"
    with pytest.raises(UnsafeXMLError) as ei:
        xmlsafe.parse_xml(p, max_bytes=1000)
    assert "1000-byte" in str(ei.value) and str(p) in str(ei.value)
    with pytest.raises(UnsafeXMLError):
        xmlsafe.parse_xml(p.read_bytes(), max_bytes=1000)
    monkeypatch.setenv("HMTT_XML_MAX_BYTES", "2000")
    assert xmlsafe.size_limit() == 2000
    with pytest.raises(UnsafeXMLError):
        xmlsafe.parse_xml(p)
    monkeypatch.setenv("HMTT_XML_MAX_BYTES", "lots")
    with pytest.raises(FormatError):
        xmlsafe.parse_xml(p)
    monkeypatch.delenv("HMTT_XML_MAX_BYTES")
    assert xmlsafe.size_limit() == xmlsafe.DEFAULT_MAX_BYTES == 512 * 1024 * 1024


def test_malformed_xml_names_file_and_line(tmp_path):
    p = tmp_path / "bad.xml"
    p.write_bytes(b'<?xml version="1.0"?>\r\n<dataset>\r\n  <frame number="0">\r\n'
                  b'  </framex>\r\n</dataset>\r\n')
    with pytest.raises(FormatError) as ei:
        xmlsafe.parse_xml(p)
    assert ei.value.path == str(p)
    assert ei.value.line == 4
    assert "line 4" in str(ei.value)


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(FormatError) as ei:
        xmlsafe.parse_xml(tmp_path / "absent.xml")
    assert "absent.xml" in str(ei.value)
    (tmp_path / "empty.xml").write_bytes(b"  \n")
    with pytest.raises(FormatError):
        xmlsafe.parse_xml(tmp_path / "empty.xml")


def test_crlf_document_keeps_line_numbers():
    tree = xmlsafe.parse_xml(b'<a>\r\n\r\n  <b/>\r\n</a>\r\n')
    assert tree.getroot()[0].sourceline == 3
