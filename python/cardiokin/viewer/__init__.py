"""The browser viewer: the built web app, the model folder it loads, and a local server.

`export.write_model_folder` writes a model (built-in, file or scenario) in the format of
docs/web.md; `export.export_web` adds the app for a self-contained static folder;
`server.serve` serves both on 127.0.0.1.
"""
