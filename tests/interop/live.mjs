// The live server through Foxglove's own WebSocket client (@foxglove/ws-protocol) and Studio's
// parseChannel: every advertised channel must parse and deliver messages that deserialize, with
// wall-clock receive times; bad requests must be answered with a status of level error.
// Usage: node live.mjs ws://127.0.0.1:PORT SECONDS MIN_CHANNELS
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
const { FoxgloveClient } = wsProtocol;
import { loadParseChannel } from "./foxglove_parser.mjs";

const [url, seconds = "6", minChannels = "1"] = process.argv.slice(2);
const parseChannel = loadParseChannel();
const problems = [];
const bySub = new Map();
const client = new FoxgloveClient({
  ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
client.on("error", (e) => problems.push(`client error: ${e.message ?? e}`));
client.on("advertise", (channels) => {
  for (const ch of channels) {
    try {
      const p = parseChannel({
        messageEncoding: ch.encoding,
        schema: {
          name: ch.schemaName,
          encoding: ch.schemaEncoding,
          data: new TextEncoder().encode(ch.schema),
        },
      });
      bySub.set(client.subscribe(ch.id), { ...p, topic: ch.topic, messages: 0 });
    } catch (e) {
      problems.push(`${ch.topic} (${ch.schemaName}) dropped by parseChannel: ${e.message}`);
    }
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const p = bySub.get(subscriptionId);
  if (!p) return problems.push(`message for unknown subscription ${subscriptionId}`);
  try {
    p.deserialize(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    p.messages += 1;
  } catch (e) {
    problems.push(`${p.topic}: message does not deserialize: ${e.message}`);
  }
  if (timestamp < 1_600_000_000_000_000_000n) problems.push(`${p.topic}: receive time ${timestamp} is not a wall-clock time`);
});

// Bad requests on a second, raw connection: each must get a status of level error.
async function expectErrorStatus(request) {
  const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  return new Promise((resolve) => {
    const timer = setTimeout(() => {
      problems.push(`no error status for ${request}`);
      ws.close();
      resolve();
    }, 3000);
    ws.on("open", () => {
      for (const r of request) ws.send(r);
    });
    ws.on("message", (data, binary) => {
      if (binary) return;
      const m = JSON.parse(data.toString());
      if (m.op === "status") {
        if (m.level !== 2) problems.push(`status level ${m.level} (not error) for ${request}`);
        clearTimeout(timer);
        ws.close();
        resolve();
      }
    });
  });
}

await new Promise((r) => setTimeout(r, Number(seconds) * 1000));
const channelIds = [];
await expectErrorStatus([JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 4294967 }] })]);
await expectErrorStatus([
  JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 1 }] }),
  JSON.stringify({ op: "subscribe", subscriptions: [{ id: 1, channelId: 2 }] }),
]);
await expectErrorStatus([JSON.stringify({ op: "unsubscribe", subscriptionIds: [77] })]);
await expectErrorStatus([JSON.stringify({ op: "advertise", channels: [{ id: 1, topic: "/x", encoding: "json", schemaName: "x" }] })]);
client.close();
for (const p of bySub.values()) {
  if (p.messages === 0) problems.push(`${p.topic}: no message in ${seconds} s`);
}
console.log(`${url}: ${bySub.size} live channels parsed by Foxglove's parseChannel, ` +
  `${[...bySub.values()].reduce((a, p) => a + p.messages, 0)} messages deserialized`);
if (problems.length > 0 || bySub.size < Number(minChannels)) {
  console.error(`problems:\n  ${problems.slice(0, 40).join("\n  ")}`);
  process.exit(1);
}
process.exit(0);
