"""CLI verbs that need bpy (`mosque`, `lux-map`); not shipped in the extension zip."""
