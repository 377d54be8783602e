// ns3_bridge.cc -- netsim's ns-3 backend: 802.11a ad hoc or IEEE 802.15.4 broadcast over pipes.
//
// Built against Debian's ns-3 3.37 (libns3-dev) by netsim/ns3.py on first use. The
// Python side owns time: it sends commands on stdin, one per line, and reads the
// replies on stdout, one per line (times in integer nanoseconds):
//
//   config KEY=VALUE ...        once, first: the radio (radio=wifi or radio=lrwpan; see
//                               BuildWifi and BuildLrWpan)
//   pos NODE X Y                a node is at (X, Y) metres from now on
//   send T NODE ID SIZES        node NODE broadcasts message ID at time T (>= now); SIZES
//                               is the comma-separated payload bytes of its frames (Wi-Fi:
//                               one frame; LR-WPAN: the fragments, sent one after another)
//   advance T STOP              run until T; if STOP is 1, stop early at the first
//                               delivery (the deliveries of that instant are reported)
//   quit
//
// Replies to advance, in time order, then a final line:
//   tx T NODE ID FRAG MPDU_BYTES DURATION_NS   frame FRAG of message ID started on the air
//   rx T NODE ID                               NODE's MAC delivered every frame of ID
//   drop T NODE ID FRAG REASON                 NODE's PHY dropped frame FRAG of ID
//   done T NODE ID                             the last frame of ID left the air
//   giveup T NODE ID                           (LR-WPAN) a frame of ID found no clear
//                                              channel: the rest of ID is not sent
//   at T                                       ns-3 stopped at T
// Errors go to stderr, prefixed "error:", and the bridge exits with status 2.
//
// Wi-Fi: the payload's first 8 bytes carry ID (big-endian), so a frame is recognised at
// every node; frames are WifiNetDevice::Send to ff:ff:ff:ff:ff:ff, EtherType 0x88B5, no
// IP; REASON is ns-3's WifiPhyRxfailureReason. Messages queue in ns-3's MAC.
//
// LR-WPAN: a packet tag carries (ID, FRAG); frames are MCPS-DATA requests to 0xffff with
// short addresses and PAN-ID compression (11 bytes of MAC header and FCS), unslotted
// CSMA-CA, no ACK. Messages queue here, one at a time in the MAC: the next frame is
// requested on the last one's MCPS-DATA.confirm. LrWpanPhy drops without a reason, so
// the bridge names one from the receiver's state: RXING (locked onto another frame),
// TXING (transmitting or turning around to), WEAK (SINR at the frame's start at most
// -5 dB), CORRUPT (bit errors), LOSS (the post-reception loss model).

#include "ns3/core-module.h"
#include "ns3/lr-wpan-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/propagation-module.h"
#include "ns3/spectrum-module.h"
#include "ns3/wifi-module.h"

#include <cstdint>
#include <deque>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

using namespace ns3;

namespace
{

const uint16_t kEtherType = 0x88B5;
const uint64_t kNone = UINT64_MAX;

NodeContainer g_nodes;
NetDeviceContainer g_devs;
std::ostringstream g_out; // replies of the current advance
bool g_stopOnRx = false;
bool g_stopped = false;
EventId g_stopAt; // the end of the current advance

void
StopNow()
{
    Simulator::Stop();
}

void
Fail(const std::string& what)
{
    std::cerr << "error: " << what << std::endl;
    std::exit(2);
}

int64_t
NowNs()
{
    return Simulator::Now().GetNanoSeconds();
}

// A message was delivered whole at `node`: report it, and stop if asked to.
void
Delivered(uint32_t node, uint64_t id)
{
    g_out << "rx " << NowNs() << " " << node << " " << id << "\n";
    if (g_stopOnRx && !g_stopped)
    {
        g_stopped = true;
        Simulator::Stop(); // after the events of this instant
    }
}

std::map<std::string, std::string>
ParseConfig(std::istringstream& line)
{
    std::map<std::string, std::string> kv;
    std::string item;
    while (line >> item)
    {
        auto eq = item.find('=');
        if (eq == std::string::npos)
        {
            Fail("config: expected KEY=VALUE, got " + item);
        }
        kv[item.substr(0, eq)] = item.substr(eq + 1);
    }
    return kv;
}

double
Num(std::map<std::string, std::string>& kv, const std::string& key)
{
    auto it = kv.find(key);
    if (it == kv.end())
    {
        Fail("config: missing " + key);
    }
    return std::stod(it->second);
}

// Nodes, positions and the shared random streams.
void
BuildNodes(std::map<std::string, std::string>& kv)
{
    RngSeedManager::SetSeed(static_cast<uint32_t>(Num(kv, "seed")));
    RngSeedManager::SetRun(static_cast<uint64_t>(Num(kv, "run")));
    g_nodes.Create(static_cast<uint32_t>(Num(kv, "n")));
    MobilityHelper mob;
    mob.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mob.Install(g_nodes);
}

Ptr<LogDistancePropagationLossModel>
PathLoss(std::map<std::string, std::string>& kv)
{
    Ptr<LogDistancePropagationLossModel> loss = CreateObject<LogDistancePropagationLossModel>();
    loss->SetAttribute("Exponent", DoubleValue(Num(kv, "exponent")));
    loss->SetAttribute("ReferenceLoss", DoubleValue(Num(kv, "refLoss")));
    loss->SetAttribute("ReferenceDistance", DoubleValue(Num(kv, "refDistance")));
    return loss;
}

Ptr<ConstantSpeedPropagationDelayModel>
Delay(std::map<std::string, std::string>& kv)
{
    Ptr<ConstantSpeedPropagationDelayModel> delay =
        CreateObject<ConstantSpeedPropagationDelayModel>();
    delay->SetAttribute("Speed", DoubleValue(Num(kv, "speed")));
    return delay;
}

// Wi-Fi (802.11a ad hoc) ----------------------------------------------------------------

uint64_t
ReadId(Ptr<const Packet> p)
{
    uint8_t b[8] = {0};
    if (p->GetSize() < 8)
    {
        return kNone;
    }
    p->CopyData(b, 8);
    uint64_t id = 0;
    for (int k = 0; k < 8; ++k)
    {
        id = (id << 8) | b[k];
    }
    return id;
}

// The data frame's id, from an MPDU as the PHY sees it (MAC header and LLC first).
uint64_t
MpduId(Ptr<const Packet> mpdu)
{
    Ptr<Packet> c = mpdu->Copy();
    WifiMacHeader hdr;
    c->RemoveHeader(hdr);
    if (!hdr.IsData())
    {
        return kNone;
    }
    LlcSnapHeader llc;
    c->RemoveHeader(llc);
    if (llc.GetType() != kEtherType)
    {
        return kNone;
    }
    return ReadId(c);
}

void
WifiSend(uint32_t node, uint32_t bytes, uint64_t id)
{
    std::vector<uint8_t> buf(bytes, 0);
    for (int k = 0; k < 8; ++k)
    {
        buf[k] = (id >> (56 - 8 * k)) & 0xff;
    }
    g_devs.Get(node)->Send(Create<Packet>(buf.data(), bytes), Mac48Address::GetBroadcast(),
                           kEtherType);
}

void
WifiTxBegin(uint32_t node, WifiConstPsduMap psdus, WifiTxVector tx, double /*powerW*/)
{
    for (auto& item : psdus)
    {
        Ptr<const WifiPsdu> psdu = item.second;
        for (auto it = psdu->begin(); it != psdu->end(); ++it)
        {
            if (!(*it)->GetHeader().IsData())
            {
                continue;
            }
            Ptr<Packet> msdu = (*it)->GetPacket()->Copy();
            LlcSnapHeader llc;
            msdu->RemoveHeader(llc);
            uint64_t id = llc.GetType() == kEtherType ? ReadId(msdu) : kNone;
            if (id != kNone)
            {
                Time d = WifiPhy::CalculateTxDuration(psdu->GetSize(), tx, WIFI_PHY_BAND_5GHZ);
                g_out << "tx " << NowNs() << " " << node << " " << id << " 0 " << psdu->GetSize()
                      << " " << d.GetNanoSeconds() << "\n";
            }
        }
    }
}

void
WifiTxEnd(uint32_t node, Ptr<const Packet> p)
{
    uint64_t id = MpduId(p);
    if (id != kNone)
    {
        g_out << "done " << NowNs() << " " << node << " " << id << "\n";
    }
}

void
WifiRxDrop(uint32_t node, Ptr<const Packet> p, WifiPhyRxfailureReason reason)
{
    uint64_t id = MpduId(p);
    if (id != kNone)
    {
        g_out << "drop " << NowNs() << " " << node << " " << id << " 0 " << reason << "\n";
    }
}

bool
WifiReceive(Ptr<NetDevice> dev, Ptr<const Packet> p, uint16_t, const Address&)
{
    uint64_t id = ReadId(p);
    if (id != kNone)
    {
        Delivered(dev->GetNode()->GetId(), id);
    }
    return true;
}

void
BuildWifi(std::map<std::string, std::string>& kv)
{
    Config::SetDefault("ns3::WifiMacQueue::MaxSize", QueueSizeValue(QueueSize("100000p")));
    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    channel->SetPropagationDelayModel(Delay(kv));
    channel->SetPropagationLossModel(PathLoss(kv));

    YansWifiPhyHelper phy;
    phy.SetChannel(channel);
    phy.Set("TxPowerStart", DoubleValue(Num(kv, "txPower")));
    phy.Set("TxPowerEnd", DoubleValue(Num(kv, "txPower")));
    phy.Set("RxSensitivity", DoubleValue(Num(kv, "rxSensitivity")));
    phy.Set("CcaSensitivity", DoubleValue(Num(kv, "ccaSensitivity")));
    phy.Set("RxNoiseFigure", DoubleValue(Num(kv, "noiseFigure")));
    const std::string model = kv["errorModel"];
    if (model == "nist")
    {
        phy.SetErrorRateModel("ns3::NistErrorRateModel");
    }
    else if (model == "yans")
    {
        phy.SetErrorRateModel("ns3::YansErrorRateModel");
    }
    else if (model != "table")
    {
        Fail("config: errorModel must be table, nist or yans");
    }
    if (Num(kv, "pd") == 0)
    {
        phy.DisablePreambleDetectionModel();
    }
    else
    {
        phy.SetPreambleDetectionModel("ns3::ThresholdPreambleDetectionModel", "Threshold",
                                      DoubleValue(Num(kv, "pdSnr")), "MinimumRssi",
                                      DoubleValue(Num(kv, "pdRssi")));
    }
    WifiHelper wifi;
    wifi.SetStandard(WIFI_STANDARD_80211a);
    const std::string mode = "OfdmRate" + kv["rate"] + "Mbps";
    wifi.SetRemoteStationManager("ns3::ConstantRateWifiManager", "DataMode", StringValue(mode),
                                 "ControlMode", StringValue("OfdmRate6Mbps"), "NonUnicastMode",
                                 StringValue(mode));
    WifiMacHelper mac;
    mac.SetType("ns3::AdhocWifiMac");
    g_devs = wifi.Install(phy, mac, g_nodes);
    double lossP = Num(kv, "lossP");
    for (uint32_t i = 0; i < g_nodes.GetN(); ++i)
    {
        Ptr<WifiNetDevice> dev = DynamicCast<WifiNetDevice>(g_devs.Get(i));
        dev->SetReceiveCallback(MakeCallback(&WifiReceive));
        Ptr<WifiPhy> wphy = dev->GetPhy();
        wphy->TraceConnectWithoutContext("PhyTxPsduBegin", MakeBoundCallback(&WifiTxBegin, i));
        wphy->TraceConnectWithoutContext("PhyTxEnd", MakeBoundCallback(&WifiTxEnd, i));
        wphy->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&WifiRxDrop, i));
        if (lossP > 0)
        {
            Ptr<RateErrorModel> em = CreateObject<RateErrorModel>();
            em->SetAttribute("ErrorUnit", StringValue("ERROR_UNIT_PACKET"));
            em->SetAttribute("ErrorRate", DoubleValue(lossP));
            wphy->SetPostReceptionErrorModel(em);
        }
    }
}

// LR-WPAN (IEEE 802.15.4, 2.4 GHz O-QPSK) ----------------------------------------------

// Which message and which of its frames a packet is.
class FrameTag : public Tag
{
  public:
    uint64_t id = kNone;
    uint32_t frag = 0;

    static TypeId GetTypeId()
    {
        static TypeId tid = TypeId("ns3::NetsimBridgeFrameTag")
                                .SetParent<Tag>()
                                .AddConstructor<FrameTag>();
        return tid;
    }

    TypeId GetInstanceTypeId() const override
    {
        return GetTypeId();
    }

    uint32_t GetSerializedSize() const override
    {
        return 12;
    }

    void Serialize(TagBuffer i) const override
    {
        i.WriteU64(id);
        i.WriteU32(frag);
    }

    void Deserialize(TagBuffer i) override
    {
        id = i.ReadU64();
        frag = i.ReadU32();
    }

    void Print(std::ostream& os) const override
    {
        os << "id=" << id << " frag=" << frag;
    }
};

using FrameKey = std::pair<uint64_t, uint32_t>;

FrameKey
KeyOf(Ptr<const Packet> p)
{
    FrameTag tag;
    if (!p->PeekPacketTag(tag))
    {
        return {kNone, 0};
    }
    return {tag.id, tag.frag};
}

// Bernoulli loss after reception; remembers what it dropped, so the drop is named LOSS.
std::set<std::pair<uint32_t, FrameKey>> g_lost;

class BernoulliLoss : public ErrorModel
{
  public:
    static TypeId GetTypeId()
    {
        static TypeId tid =
            TypeId("ns3::NetsimBridgeBernoulliLoss").SetParent<ErrorModel>();
        return tid;
    }

    BernoulliLoss(uint32_t node, double p)
        : m_node(node),
          m_p(p),
          m_rv(CreateObject<UniformRandomVariable>())
    {
    }

  private:
    bool DoCorrupt(Ptr<Packet> p) override
    {
        bool lost = m_rv->GetValue() < m_p;
        if (lost)
        {
            g_lost.insert({m_node, KeyOf(p)});
        }
        return lost;
    }

    void DoReset() override
    {
    }

    uint32_t m_node;
    double m_p;
    Ptr<UniformRandomVariable> m_rv;
};

struct Message
{
    uint64_t id;
    std::vector<uint32_t> sizes;
};

struct WpanNode
{
    std::deque<Message> queue; // the front one is in the MAC
    size_t next = 0;           // the front message's next frame
    LrWpanPhyEnumeration trx = IEEE_802_15_4_PHY_TRX_OFF;
    LrWpanMacState mac = MAC_IDLE;
    FrameKey locked{kNone, 0}; // the frame the PHY last locked onto
};

std::vector<WpanNode> g_wpan;
std::map<uint64_t, uint32_t> g_frames;                // message -> its number of frames
std::map<std::pair<uint64_t, uint32_t>, uint32_t> g_got; // (message, node) -> frames in order

Ptr<LrWpanNetDevice>
Wpan(uint32_t node)
{
    return DynamicCast<LrWpanNetDevice>(g_devs.Get(node));
}

void
WpanRequest(uint32_t node)
{
    WpanNode& st = g_wpan[node];
    const Message& m = st.queue.front();
    std::vector<uint8_t> buf(m.sizes[st.next], 0);
    Ptr<Packet> p = Create<Packet>(buf.data(), buf.size());
    FrameTag tag;
    tag.id = m.id;
    tag.frag = static_cast<uint32_t>(st.next);
    p->AddPacketTag(tag);
    McpsDataRequestParams params;
    params.m_srcAddrMode = SHORT_ADDR;
    params.m_dstAddrMode = SHORT_ADDR;
    params.m_dstPanId = 0;
    params.m_dstAddr = Mac16Address("ff:ff");
    params.m_msduHandle = 0;
    params.m_txOptions = 0; // no ACK
    Wpan(node)->GetMac()->McpsDataRequest(params, p);
}

void
WpanSend(uint32_t node, Message m)
{
    WpanNode& st = g_wpan[node];
    g_frames[m.id] = static_cast<uint32_t>(m.sizes.size());
    st.queue.push_back(std::move(m));
    if (st.queue.size() == 1)
    {
        st.next = 0;
        WpanRequest(node);
    }
}

// The front message is finished (sent or given up): on to the next one.
void
WpanNext(uint32_t node)
{
    WpanNode& st = g_wpan[node];
    st.queue.pop_front();
    st.next = 0;
    if (!st.queue.empty())
    {
        WpanRequest(node);
    }
}

void
WpanConfirm(uint32_t node, McpsDataConfirmParams params)
{
    WpanNode& st = g_wpan[node];
    const Message& m = st.queue.front();
    if (params.m_status == IEEE_802_15_4_SUCCESS)
    {
        st.next += 1;
        if (st.next < m.sizes.size())
        {
            Simulator::ScheduleNow(&WpanRequest, node);
            return;
        }
        g_out << "done " << NowNs() << " " << node << " " << m.id << "\n";
    }
    else if (params.m_status == IEEE_802_15_4_CHANNEL_ACCESS_FAILURE)
    {
        g_out << "giveup " << NowNs() << " " << node << " " << m.id << "\n";
    }
    else
    {
        Fail("MCPS-DATA.confirm status " + std::to_string(params.m_status));
    }
    Simulator::ScheduleNow(&WpanNext, node);
}

void
WpanIndication(uint32_t node, McpsDataIndicationParams /*params*/, Ptr<Packet> p)
{
    FrameKey key = KeyOf(p);
    if (key.first == kNone)
    {
        return;
    }
    uint32_t& got = g_got[{key.first, node}];
    if (key.second != got)
    {
        return; // an earlier frame of the message was lost: the message is
    }
    got += 1;
    if (got == g_frames[key.first])
    {
        Delivered(node, key.first);
    }
}

void
WpanTxBegin(uint32_t node, Ptr<const Packet> p)
{
    FrameKey key = KeyOf(p);
    if (key.first == kNone)
    {
        return;
    }
    // 2.4 GHz O-QPSK: a 6-byte SHR and PHR, then 32 us per byte.
    int64_t duration = (6 + static_cast<int64_t>(p->GetSize())) * 32000;
    g_out << "tx " << NowNs() << " " << node << " " << key.first << " " << key.second << " "
          << p->GetSize() << " " << duration << "\n";
}

void
WpanRxBegin(uint32_t node, Ptr<const Packet> p)
{
    g_wpan[node].locked = KeyOf(p);
}

void
WpanRxDrop(uint32_t node, Ptr<const Packet> p)
{
    FrameKey key = KeyOf(p);
    if (key.first == kNone)
    {
        return;
    }
    WpanNode& st = g_wpan[node];
    const char* reason;
    auto lost = g_lost.find({node, key});
    if (lost != g_lost.end())
    {
        g_lost.erase(lost);
        reason = "LOSS";
    }
    else if (st.locked == key)
    {
        // The end of a frame the PHY was locked onto.
        reason = st.mac == MAC_SENDING ? "TXING" : "CORRUPT";
        st.locked = {kNone, 0};
    }
    else if (st.trx == IEEE_802_15_4_PHY_BUSY_RX)
    {
        reason = "RXING";
    }
    else if (st.trx == IEEE_802_15_4_PHY_RX_ON && st.mac != MAC_SENDING)
    {
        reason = "WEAK";
    }
    else
    {
        reason = "TXING";
    }
    g_out << "drop " << NowNs() << " " << node << " " << key.first << " " << key.second << " "
          << reason << "\n";
}

void
WpanTrx(uint32_t node, Time, LrWpanPhyEnumeration, LrWpanPhyEnumeration now)
{
    g_wpan[node].trx = now;
}

void
WpanMacState(uint32_t node, LrWpanMacState, LrWpanMacState now)
{
    g_wpan[node].mac = now;
}

void
BuildLrWpan(std::map<std::string, std::string>& kv)
{
    Ptr<SingleModelSpectrumChannel> channel = CreateObject<SingleModelSpectrumChannel>();
    channel->AddPropagationLossModel(PathLoss(kv));
    channel->SetPropagationDelayModel(Delay(kv));
    // The helper disposes of its channel when it is destroyed: it lives as long as the run.
    static LrWpanHelper helper;
    helper.SetChannel(channel);
    g_devs = helper.Install(g_nodes);
    helper.AssociateToPan(g_devs, 0);
    uint32_t n = g_nodes.GetN();
    g_wpan.assign(n, WpanNode());
    double lossP = Num(kv, "lossP");
    LrWpanSpectrumValueHelper psd;
    for (uint32_t i = 0; i < n; ++i)
    {
        Ptr<LrWpanNetDevice> dev = Wpan(i);
        Ptr<LrWpanMac> mac = dev->GetMac();
        Ptr<LrWpanPhy> phy = dev->GetPhy();
        Ptr<LrWpanCsmaCa> csma = dev->GetCsmaCa();
        csma->SetMacMaxBE(static_cast<uint8_t>(Num(kv, "maxBE"))); // first: min <= max
        csma->SetMacMinBE(static_cast<uint8_t>(Num(kv, "minBE")));
        csma->SetMacMaxCSMABackoffs(static_cast<uint8_t>(Num(kv, "maxBackoffs")));
        phy->SetTxPowerSpectralDensity(psd.CreateTxPowerSpectralDensity(Num(kv, "txPower"), 11));
        mac->SetMcpsDataConfirmCallback(MakeBoundCallback(&WpanConfirm, i));
        mac->SetMcpsDataIndicationCallback(MakeBoundCallback(&WpanIndication, i));
        mac->TraceConnectWithoutContext("MacStateValue", MakeBoundCallback(&WpanMacState, i));
        phy->TraceConnectWithoutContext("TrxState", MakeBoundCallback(&WpanTrx, i));
        phy->TraceConnectWithoutContext("PhyTxBegin", MakeBoundCallback(&WpanTxBegin, i));
        phy->TraceConnectWithoutContext("PhyRxBegin", MakeBoundCallback(&WpanRxBegin, i));
        phy->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&WpanRxDrop, i));
        if (lossP > 0)
        {
            phy->SetAttribute("PostReceptionErrorModel",
                              PointerValue(Create<BernoulliLoss>(i, lossP)));
        }
    }
}

// Where each radio is, for the bridge's commands.
bool g_lrwpan = false;

void
Build(std::map<std::string, std::string>& kv)
{
    BuildNodes(kv);
    const std::string radio = kv["radio"];
    if (radio == "wifi")
    {
        BuildWifi(kv);
    }
    else if (radio == "lrwpan")
    {
        g_lrwpan = true;
        BuildLrWpan(kv);
    }
    else
    {
        Fail("config: radio must be wifi or lrwpan, got " + radio);
    }
}

void
Send(uint32_t node, Message m)
{
    if (g_lrwpan)
    {
        WpanSend(node, std::move(m));
    }
    else
    {
        WifiSend(node, m.sizes[0], m.id);
    }
}

std::vector<uint32_t>
ParseSizes(const std::string& text)
{
    std::vector<uint32_t> sizes;
    std::stringstream items(text);
    std::string item;
    while (std::getline(items, item, ','))
    {
        sizes.push_back(static_cast<uint32_t>(std::stoul(item)));
    }
    return sizes;
}

} // namespace

int
main(int /*argc*/, char* /*argv*/[])
{
    std::ios::sync_with_stdio(false);
    std::string raw;
    bool built = false;
    while (std::getline(std::cin, raw))
    {
        std::istringstream line(raw);
        std::string cmd;
        line >> cmd;
        if (cmd.empty())
        {
            continue;
        }
        if (cmd == "config")
        {
            auto kv = ParseConfig(line);
            Build(kv);
            built = true;
            std::cout << "ready" << std::endl;
            continue;
        }
        if (!built)
        {
            Fail("the first command must be config");
        }
        if (cmd == "pos")
        {
            uint32_t node;
            double x;
            double y;
            line >> node >> x >> y;
            if (!line || node >= g_nodes.GetN())
            {
                Fail("pos: bad line: " + raw);
            }
            g_nodes.Get(node)->GetObject<MobilityModel>()->SetPosition(Vector(x, y, 0.0));
        }
        else if (cmd == "send")
        {
            int64_t t;
            uint32_t node;
            std::string sizes;
            Message m;
            line >> t >> node >> m.id >> sizes;
            if (!line || node >= g_nodes.GetN())
            {
                Fail("send: bad line: " + raw);
            }
            m.sizes = ParseSizes(sizes);
            if (m.sizes.empty() || (!g_lrwpan && (m.sizes.size() != 1 || m.sizes[0] < 8)))
            {
                Fail("send: bad sizes: " + raw);
            }
            if (t < NowNs())
            {
                Fail("send: time " + std::to_string(t) + " is before now " +
                     std::to_string(NowNs()));
            }
            Simulator::Schedule(NanoSeconds(t - NowNs()), &Send, node, m);
        }
        else if (cmd == "advance")
        {
            int64_t t;
            int stop;
            line >> t >> stop;
            if (!line)
            {
                Fail("advance: bad line: " + raw);
            }
            g_stopOnRx = stop != 0;
            g_stopped = false;
            if (t > NowNs())
            {
                g_stopAt = Simulator::Schedule(NanoSeconds(t - NowNs()), &StopNow);
                Simulator::Run();
                Simulator::Cancel(g_stopAt); // stopped early: this end is not reached
            }
            std::cout << g_out.str() << "at " << NowNs() << std::endl;
            g_out.str("");
            g_out.clear();
        }
        else if (cmd == "quit")
        {
            break;
        }
        else
        {
            Fail("unknown command: " + cmd);
        }
    }
    Simulator::Destroy();
    return 0;
}
