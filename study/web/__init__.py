"""The participant's browser interface: a local web server the session loop drives.

- `server`: ``study run --participant N`` for a person: uvicorn in a background thread, the
  session loop in the main thread (Ctrl-C stops it as it stops a simulated run).
- `app`: the Starlette application (page, static files, the websocket, the session token).
- `hub`: where the websocket handler and the session thread meet (thread-safe), and the checks on
  every message a browser sends.
- `participant`: `WebParticipant`, the `study.participants.Participant` a person plays.
- `frames`, `keys`, `text`: what goes into a frame message, the key-layout picture, paragraphs.
- `testing`: a scripted participant in headless Chromium, for the tests and the benchmark.
"""
