// A WebSocket relay between Foxglove Studio 1.48 and the stack's live server: Studio 1.48
// (@foxglove/ws-protocol 0.5) asks for the subprotocol "foxglove.websocket.v1", the Foxglove
// SDK 0.30 server accepts only "foxglove.sdk.v1" (HTTP 400 otherwise). The relay accepts the
// former and connects upstream with the latter, passing every frame through unchanged; it
// retries upstream until the server is up.
//   node relay.js LISTEN_PORT ws://UPSTREAM
const WebSocket = require("ws");

const [listenPort, upstream] = process.argv.slice(2);
const wss = new WebSocket.Server({
  host: "127.0.0.1",
  port: Number(listenPort),
  handleProtocols: (protos) => (protos.has("foxglove.websocket.v1") ? "foxglove.websocket.v1" : false),
});
wss.on("connection", (client) => {
  const pending = [];
  let up;
  let opened = false;
  let closed = false;
  client.on("message", (data, binary) => {
    if (up?.readyState === WebSocket.OPEN) up.send(data, { binary });
    else pending.push([data, binary]);
  });
  client.on("close", () => { closed = true; up?.close(); });
  const connect = () => {
    if (closed) return;
    up = new WebSocket(upstream, ["foxglove.sdk.v1"]);
    up.on("open", () => {
      opened = true;
      console.error(`relay: upstream ${upstream} open (${up.protocol})`);
      for (const [data, binary] of pending.splice(0)) up.send(data, { binary });
    });
    up.on("message", (data, binary) => { if (client.readyState === WebSocket.OPEN) client.send(data, { binary }); });
    up.on("error", () => {});
    up.on("close", () => { if (opened) client.close(); else setTimeout(connect, 200); });
  };
  connect();
});
console.error(`relay: ws://127.0.0.1:${listenPort} (foxglove.websocket.v1) -> ${upstream} (foxglove.sdk.v1)`);
