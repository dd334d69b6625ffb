"""The XML of a Collada (.dae) file, parsed safely: one parser for the scene reader and the mesh loader's gate.

A .dae file is XML, and XML can carry entity declarations: ``<!ENTITY a "&b;&b;...">`` nested a few levels
expands a kilobyte into gigabytes (the "billion laughs"), and ``<!ENTITY x SYSTEM "file:///...">`` reads
another file into the document (XXE). A Collada file needs neither, so :func:`parse_collada`

- parses with lxml without resolving entities, without the network, without a DTD and without
  ``huge_tree`` (libxml2's limits on depth, text size and entity amplification stay on), and
- refuses a document whose internal DTD declares any entity, so that no later parser (pycollada's, which
  turns ``huge_tree`` on) ever sees one.

Only a document that fails on one of those limits (a text node over 10 MB: the ``<float_array>`` of a mesh
of about a million vertices; nesting deeper than 256) is parsed again with ``huge_tree``, and only when its
bytes hold no ``<!ENTITY`` at all and it is UTF-8 (or ASCII), so that the bytes show every declaration:
what ``huge_tree`` relaxes besides size is the bound on entity expansion, and there is then none to expand.

Every failure is one :class:`~softrender.errors.SceneError` whose message is a phrase the caller puts after
the file's name (``cannot be read: ...``).
"""

from __future__ import annotations

from softrender.errors import SceneError

#: The namespaces of Collada 1.4 and 1.5 (a file without one is read too).
NAMESPACES = ("http://www.collada.org/2005/11/COLLADASchema", "http://www.collada.org/2008/03/COLLADASchema")


def local(tag) -> str:
    """The tag without its namespace: ``{ns}node`` -> ``node`` (comments and the like give ``""``)."""
    return tag.rpartition("}")[2] if isinstance(tag, str) else ""


def parse_collada(data: bytes):
    """The root ``<COLLADA>`` element of ``data``, parsed safely (see the module docstring).

    Raises
    ------
    SceneError
        Not well-formed XML, an entity declaration, or a root that is not ``<COLLADA>`` (no file named).
    """
    from lxml import etree

    def parse(huge: bool):
        parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, dtd_validation=False,
                                 huge_tree=huge, remove_comments=True, remove_pis=True)
        return etree.fromstring(data, parser)

    try:
        root = parse(huge=False)
    except etree.XMLSyntaxError as e:
        if "XML_PARSE_HUGE" not in str(e.msg):  # libxml2 names the option in the errors of its size limits
            raise SceneError(f"it is not well-formed XML ({e.msg})") from None
        if b"<!ENTITY" in data or b"\0" in data[:4] or data[:2] in (b"\xff\xfe", b"\xfe\xff"):
            raise SceneError(f"it is too large for the XML limits ({e.msg}) and not plain UTF-8 without entity "
                             f"declarations, the only kind read beyond them") from None
        try:
            root = parse(huge=True)
        except etree.XMLSyntaxError as e:
            raise SceneError(f"it is not well-formed XML ({e.msg})") from None
    dtd = root.getroottree().docinfo.internalDTD
    if dtd is not None and any(True for _ in dtd.iterentities()):
        raise SceneError("it declares XML entities, which a Collada file does not need (refused: an entity "
                         "can expand without bound or read other files)")
    if local(root.tag) != "COLLADA" or (etree.QName(root).namespace not in (None, *NAMESPACES)):
        raise SceneError(f"its root element is <{local(root.tag) or root.tag}>, not <COLLADA>")
    return root
