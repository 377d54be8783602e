// ns3_bridge.cc -- netsim's ns-3 backend: 802.11a/g ad hoc broadcast driven over pipes.
//
// Built against Debian's ns-3 3.37 (libns3-dev) by netsim/ns3.py on first use. The
// Python side owns time: it sends commands on stdin, one per line, and reads the
// replies on stdout, one per line (times in integer nanoseconds):
//
//   config KEY=VALUE ...        once, first: the radio (see ParseConfig)
//   pos NODE X Y                a node is at (X, Y) metres from now on
//   send T NODE BYTES ID        node NODE broadcasts a BYTES-byte payload at time T (>= now)
//   advance T STOP              run until T; if STOP is 1, stop early at the first
//                               delivery (the deliveries of that instant are reported)
//   quit
//
// Replies to advance, in time order, then a final line:
//   tx T NODE ID MPDU_BYTES DURATION_NS    a data frame started on the air
//   rx T NODE ID                            NODE's MAC delivered frame ID
//   drop T NODE ID REASON                   NODE's PHY dropped frame ID (ns-3's reason)
//   at T                                    ns-3 stopped at T
// Errors go to stderr, prefixed "error:", and the bridge exits with status 2.
//
// The payload's first 8 bytes carry ID (big-endian), so a frame is recognised at every
// node; frames are WifiNetDevice::Send to ff:ff:ff:ff:ff:ff, EtherType 0x88B5, no IP.

#include "ns3/core-module.h"
#include "ns3/mobility-module.h"
#include "ns3/network-module.h"
#include "ns3/propagation-module.h"
#include "ns3/wifi-module.h"

#include <cstdint>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

using namespace ns3;

namespace
{

const uint16_t kEtherType = 0x88B5;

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

uint64_t
ReadId(Ptr<const Packet> p)
{
    uint8_t b[8] = {0};
    if (p->GetSize() < 8)
    {
        return UINT64_MAX;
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
        return UINT64_MAX;
    }
    LlcSnapHeader llc;
    c->RemoveHeader(llc);
    if (llc.GetType() != kEtherType)
    {
        return UINT64_MAX;
    }
    return ReadId(c);
}

void
Send(uint32_t node, uint32_t bytes, uint64_t id)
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
TxPsduBegin(uint32_t node, WifiConstPsduMap psdus, WifiTxVector tx, double /*powerW*/)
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
            uint64_t id = llc.GetType() == kEtherType ? ReadId(msdu) : UINT64_MAX;
            if (id != UINT64_MAX)
            {
                Time d = WifiPhy::CalculateTxDuration(psdu->GetSize(), tx, WIFI_PHY_BAND_5GHZ);
                g_out << "tx " << Simulator::Now().GetNanoSeconds() << " " << node << " " << id
                      << " " << psdu->GetSize() << " " << d.GetNanoSeconds() << "\n";
            }
        }
    }
}

void
RxDrop(uint32_t node, Ptr<const Packet> p, WifiPhyRxfailureReason reason)
{
    uint64_t id = MpduId(p);
    if (id == UINT64_MAX)
    {
        return;
    }
    g_out << "drop " << Simulator::Now().GetNanoSeconds() << " " << node << " " << id << " "
          << reason << "\n";
}

bool
Receive(Ptr<NetDevice> dev, Ptr<const Packet> p, uint16_t, const Address&)
{
    uint64_t id = ReadId(p);
    if (id != UINT64_MAX)
    {
        g_out << "rx " << Simulator::Now().GetNanoSeconds() << " " << dev->GetNode()->GetId()
              << " " << id << "\n";
        if (g_stopOnRx && !g_stopped)
        {
            g_stopped = true;
            Simulator::Stop(); // after the events of this instant
        }
    }
    return true;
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

void
Build(std::map<std::string, std::string>& kv)
{
    uint32_t n = static_cast<uint32_t>(Num(kv, "n"));
    RngSeedManager::SetSeed(static_cast<uint32_t>(Num(kv, "seed")));
    RngSeedManager::SetRun(static_cast<uint64_t>(Num(kv, "run")));
    Config::SetDefault("ns3::WifiMacQueue::MaxSize", QueueSizeValue(QueueSize("100000p")));
    g_nodes.Create(n);
    MobilityHelper mob;
    mob.SetMobilityModel("ns3::ConstantPositionMobilityModel");
    mob.Install(g_nodes);

    Ptr<YansWifiChannel> channel = CreateObject<YansWifiChannel>();
    Ptr<ConstantSpeedPropagationDelayModel> delay =
        CreateObject<ConstantSpeedPropagationDelayModel>();
    delay->SetAttribute("Speed", DoubleValue(Num(kv, "speed")));
    channel->SetPropagationDelayModel(delay);
    Ptr<LogDistancePropagationLossModel> loss = CreateObject<LogDistancePropagationLossModel>();
    loss->SetAttribute("Exponent", DoubleValue(Num(kv, "exponent")));
    loss->SetAttribute("ReferenceLoss", DoubleValue(Num(kv, "refLoss")));
    loss->SetAttribute("ReferenceDistance", DoubleValue(Num(kv, "refDistance")));
    channel->SetPropagationLossModel(loss);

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
    for (uint32_t i = 0; i < n; ++i)
    {
        Ptr<WifiNetDevice> dev = DynamicCast<WifiNetDevice>(g_devs.Get(i));
        dev->SetReceiveCallback(MakeCallback(&Receive));
        Ptr<WifiPhy> wphy = dev->GetPhy();
        wphy->TraceConnectWithoutContext("PhyTxPsduBegin", MakeBoundCallback(&TxPsduBegin, i));
        wphy->TraceConnectWithoutContext("PhyRxDrop", MakeBoundCallback(&RxDrop, i));
        if (lossP > 0)
        {
            Ptr<RateErrorModel> em = CreateObject<RateErrorModel>();
            em->SetAttribute("ErrorUnit", StringValue("ERROR_UNIT_PACKET"));
            em->SetAttribute("ErrorRate", DoubleValue(lossP));
            wphy->SetPostReceptionErrorModel(em);
        }
    }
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
            uint32_t bytes;
            uint64_t id;
            line >> t >> node >> bytes >> id;
            if (!line || node >= g_nodes.GetN() || bytes < 8)
            {
                Fail("send: bad line: " + raw);
            }
            int64_t now = Simulator::Now().GetNanoSeconds();
            if (t < now)
            {
                Fail("send: time " + std::to_string(t) + " is before now " + std::to_string(now));
            }
            Simulator::Schedule(NanoSeconds(t - now), &Send, node, bytes, id);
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
            int64_t now = Simulator::Now().GetNanoSeconds();
            if (t > now)
            {
                g_stopAt = Simulator::Schedule(NanoSeconds(t - now), &StopNow);
                Simulator::Run();
                Simulator::Cancel(g_stopAt); // stopped early: this end is not reached
            }
            std::cout << g_out.str() << "at " << Simulator::Now().GetNanoSeconds() << std::endl;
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
