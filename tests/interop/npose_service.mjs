// The live server's `npose` service through Foxglove's own WebSocket client
// (@foxglove/ws-protocol): the server advertises it with capability `services`; a call made at
// once is answered (a refusal: the wearer has not stood still for 2 s yet), a call after
// WAIT seconds is refused too (`--motion still` stands with the elbows bent: no N-pose, each
// segment's offset named) and one with {"force": true} re-takes it; a call of an unknown
// service is a serviceCallFailure.
// Usage: node npose_service.mjs ws://127.0.0.1:PORT WAIT_SECONDS
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
const { FoxgloveClient } = wsProtocol;

const [url, wait = "4"] = process.argv.slice(2);
const problems = [];
const client = new FoxgloveClient({
  ws: new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]),
});
client.on("error", (e) => problems.push(`client error: ${e.message ?? e}`));
let capabilities = [];
client.on("serverInfo", (info) => (capabilities = info.capabilities));
const services = new Promise((resolve) => client.on("advertiseServices", resolve));
const pending = new Map();
client.on("serviceCallResponse", ({ callId, encoding, data }) => {
  const done = pending.get(callId);
  if (!done) return problems.push(`response to unknown call ${callId}`);
  if (encoding !== "json") problems.push(`call ${callId}: response encoding ${encoding}`);
  done({ response: JSON.parse(new TextDecoder().decode(data)) });
});
client.on("serviceCallFailure", ({ callId, message }) => pending.get(callId)?.({ failure: message }));
function call(serviceId, callId, request = "{}") {
  return new Promise((resolve) => {
    const timer = setTimeout(() => resolve({ failure: "no answer in 10 s" }), 10000);
    pending.set(callId, (a) => {
      clearTimeout(timer);
      resolve(a);
    });
    client.sendServiceCallRequest({
      serviceId,
      callId,
      encoding: "json",
      data: new DataView(new TextEncoder().encode(request).buffer),
    });
  });
}

const started = Date.now();
const [npose] = (await services).filter((s) => s.name === "npose");
if (!npose) problems.push("no service named npose advertised");
if (!capabilities.includes("services")) problems.push(`capabilities ${capabilities}: no "services"`);
const early = await call(npose.id, 1);
if (early.response?.retaken !== false) problems.push(`early call: ${JSON.stringify(early)} (expected a refusal)`);
const unknown = await call(npose.id + 100, 2);
if (!unknown.failure?.includes("no service")) problems.push(`unknown service: ${JSON.stringify(unknown)}`);
await new Promise((r) => setTimeout(r, Math.max(0, Number(wait) * 1000 - (Date.now() - started))));
const bent = await call(npose.id, 3);
if (bent.response?.retaken !== false || !bent.response?.message.includes("not an N-pose"))
  problems.push(`late call: ${JSON.stringify(bent)} (expected a refusal: not an N-pose)`);
const late = await call(npose.id, 4, '{"force": true}');
if (late.response?.retaken !== true) problems.push(`forced call: ${JSON.stringify(late)} (expected a re-take)`);
client.close();
console.log(`${url}: npose refused at once (${early.response?.message}), refused after ${wait} s (${bent.response?.message}), forced (${late.response?.message})`);
if (problems.length > 0) {
  console.error(`problems:\n  ${problems.join("\n  ")}`);
  process.exit(1);
}
process.exit(0);
